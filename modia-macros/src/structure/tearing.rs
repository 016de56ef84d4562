//! Tearing of an algebraic loop: a few tearing variables and residual
//! equations, so that every other unknown of the loop follows from one
//! equation solved symbolically, in sequence.
//!
//! Greedy, as in ModiaBase's `Tearing`: while some unused equation has a
//! single unknown left that it can be solved for, solve it; otherwise make
//! one more unknown a tearing variable, preferring unknowns with a `start`
//! value and then those that occur in the most unused equations (each of
//! which it brings closer to solvable). The equations left over are the
//! residuals, one per tearing variable.
//!
//! A [`LoopUnit`] (an ANN slot) is evaluated as a whole once everything it
//! reads is known, and its unknowns come from it alone: they are tearing
//! variables only when no other unknown is left to choose (two slots
//! feeding each other), and then the unit's equation for such an unknown
//! is a residual, `unknown − unit's value`.

use crate::symbolic::{BinOp, Expr, solve_for};

/// One equation of the loop solved for one of its unknowns.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// Index into the loop's equations.
    pub equation: usize,
    /// Index into the loop's unknowns.
    pub unknown: usize,
    /// The unknown's value from the tearing variables and earlier solutions.
    pub solution: Expr,
}

/// A unit of the loop: equations evaluated as a whole, each computing the
/// unknown of the same index (the matching's choice).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoopUnit {
    /// Indices into the loop's equations (and unknowns).
    pub equations: Vec<usize>,
    /// The other unknowns of the loop that it reads.
    pub reads: Vec<usize>,
}

/// One step of the sequence that computes the loop's other unknowns.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// One equation solved for one unknown.
    Solved(Solved),
    /// Unit number `k` of the loop's units.
    Unit(usize),
}

/// The result of tearing one loop; indices are into the loop's own lists.
#[derive(Debug, Clone, PartialEq)]
pub struct Tearing {
    /// The tearing variables (iteration variables).
    pub tearing: Vec<usize>,
    /// The residual equations, as many as tearing variables.
    pub residuals: Vec<usize>,
    /// The steps that compute the other unknowns, in order.
    pub inner: Vec<Step>,
}

/// Tears the loop of `equations` (`lhs = rhs`) in `unknowns` (each an
/// [`Expr::Var`] or [`Expr::Der`] leaf); `has_start[u]` tells whether
/// unknown `u` has a `start` value; `units` are evaluated as a whole.
pub fn tear(
    equations: &[(&Expr, &Expr)],
    unknowns: &[Expr],
    has_start: &[bool],
    units: &[LoopUnit],
) -> Tearing {
    let occurs = |e: usize, u: usize| {
        let (l, r) = equations[e];
        l.any(&|s| *s == unknowns[u]) || r.any(&|s| *s == unknowns[u])
    };
    // Equation `i` computes unknown `i`: a unit's equations and unknowns
    // have the same indices.
    let mut in_unit = vec![false; equations.len()];
    for unit in units {
        for &e in &unit.equations {
            in_unit[e] = true;
        }
    }
    let mut known = vec![false; unknowns.len()];
    let mut used = vec![false; equations.len()];
    let mut unit_done = vec![false; units.len()];
    let mut unit_residual = vec![false; equations.len()];
    let mut result = Tearing {
        tearing: Vec::new(),
        residuals: Vec::new(),
        inner: Vec::new(),
    };
    while known.iter().any(|k| !k) {
        let solvable = (0..equations.len())
            .filter(|&e| !used[e] && !in_unit[e])
            .find_map(|e| {
                let mut open = (0..unknowns.len()).filter(|&u| !known[u] && occurs(e, u));
                let (Some(u), None) = (open.next(), open.next()) else {
                    return None;
                };
                if in_unit[u] {
                    return None;
                }
                let (l, r) = equations[e];
                solve_for(l, r, &unknowns[u]).ok().map(|s| (e, u, s))
            });
        if let Some((equation, unknown, solution)) = solvable {
            used[equation] = true;
            known[unknown] = true;
            result.inner.push(Step::Solved(Solved {
                equation,
                unknown,
                solution,
            }));
            continue;
        }
        let ready =
            (0..units.len()).find(|&k| !unit_done[k] && units[k].reads.iter().all(|&u| known[u]));
        if let Some(k) = ready {
            unit_done[k] = true;
            for &e in &units[k].equations {
                used[e] = true;
                unit_residual[e] = std::mem::replace(&mut known[e], true);
            }
            result.inner.push(Step::Unit(k));
            continue;
        }
        // A unit's unknown only if it lets another unit go ahead.
        let score = |u: usize| {
            let count = (0..equations.len())
                .filter(|&e| !used[e] && occurs(e, u))
                .count();
            let awaited = (0..units.len()).any(|k| !unit_done[k] && units[k].reads.contains(&u));
            (!in_unit[u], awaited, has_start[u], count)
        };
        let u = (0..unknowns.len())
            .filter(|&u| !known[u])
            .rev()
            .max_by_key(|&u| score(u))
            .expect("an unknown is left");
        known[u] = true;
        result.tearing.push(u);
    }
    // Every unit is evaluated, even one whose unknowns all became tearing
    // variables before it was ready.
    for k in (0..units.len()).filter(|&k| !unit_done[k]) {
        for &e in &units[k].equations {
            used[e] = true;
            unit_residual[e] = true;
        }
        result.inner.push(Step::Unit(k));
    }
    result.residuals = (0..equations.len())
        .filter(|&e| !used[e] || unit_residual[e])
        .collect();
    result
}

/// Whether the torn loop is linear: every inner solution and every
/// residual `lhs − rhs` is affine in the tearing variables (coefficients
/// may depend on anything known before the loop).
/// A loop with a unit is not: a network may replace the unit's equations.
pub fn is_linear(equations: &[(&Expr, &Expr)], unknowns: &[Expr], torn: &Tearing) -> bool {
    // The degree in the tearing variables of each unknown, once known.
    let mut degree: Vec<Option<u8>> = vec![None; unknowns.len()];
    for &t in &torn.tearing {
        degree[t] = Some(1);
    }
    let leaf = |degree: &[Option<u8>], e: &Expr| {
        unknowns
            .iter()
            .position(|u| u == e)
            .map(|u| degree[u].expect("tearing order defines every unknown before use"))
    };
    for step in &torn.inner {
        let Step::Solved(s) = step else {
            return false;
        };
        match affine_degree(&s.solution, &|e| leaf(&degree, e)) {
            Some(d) => degree[s.unknown] = Some(d),
            None => return false,
        }
    }
    torn.residuals.iter().all(|&r| {
        let (l, rhs) = equations[r];
        let residual = Expr::bin(BinOp::Sub, l.clone(), rhs.clone());
        affine_degree(&residual, &|e| leaf(&degree, e)).is_some()
    })
}

/// 0 if `e` does not depend on the tearing variables, 1 if it is affine in
/// them, `None` if nonlinear; `leaf` gives the degree of the loop's unknowns
/// (`None` for anything known).
fn affine_degree(e: &Expr, leaf: &impl Fn(&Expr) -> Option<u8>) -> Option<u8> {
    let d = |e: &Expr| affine_degree(e, leaf);
    let constant = |args: &[Expr]| args.iter().all(|a| d(a) == Some(0)).then_some(0);
    match e {
        Expr::Var(_) | Expr::Der(_) => Some(leaf(e).unwrap_or(0)),
        Expr::Const(_) | Expr::Time | Expr::Param(_) | Expr::Shared(_) => Some(0),
        Expr::Neg(a) => d(a),
        Expr::Bin(op, a, b) => {
            let (da, db) = (d(a)?, d(b)?);
            match op {
                BinOp::Add | BinOp::Sub => Some(da.max(db)),
                BinOp::Mul => (da + db <= 1).then_some(da + db),
                BinOp::Div => (db == 0).then_some(da),
            }
        }
        Expr::Call(_, args) | Expr::User(_, args) => constant(args),
        Expr::Powi(a, n) => match (d(a)?, n) {
            (0, _) => Some(0),
            (da, 1) => Some(da),
            _ => None,
        },
        Expr::If(c, a, b) => {
            let mut cond = Vec::new();
            c.visit(&mut |s| cond.push(s.clone()));
            constant(&cond)?;
            Some(d(a)?.max(d(b)?))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::build::{c, v};

    fn add(a: Expr, b: Expr) -> Expr {
        Expr::bin(BinOp::Add, a, b)
    }
    fn mul(a: Expr, b: Expr) -> Expr {
        Expr::bin(BinOp::Mul, a, b)
    }
    fn sin(a: Expr) -> Expr {
        Expr::Call(crate::symbolic::Func::Sin, vec![a])
    }

    fn pairs(eqs: &[(Expr, Expr)]) -> Vec<(&Expr, &Expr)> {
        eqs.iter().map(|(l, r)| (l, r)).collect()
    }

    #[test]
    fn a_two_equation_loop_needs_one_tearing_variable() {
        // a = b + x, b = 2 a  (x known, var 2)
        let eqs = [(v(0), add(v(1), v(2))), (v(1), mul(c(2.0), v(0)))];
        let unknowns = [v(0), v(1)];
        let t = tear(&pairs(&eqs), &unknowns, &[false, false], &[]);
        assert_eq!(t.tearing.len(), 1);
        assert_eq!(t.residuals.len(), 1);
        assert_eq!(t.inner.len(), 1);
        assert!(is_linear(&pairs(&eqs), &unknowns, &t));
    }

    #[test]
    fn a_start_value_decides_the_tearing_variable() {
        let eqs = [(v(0), add(v(1), v(2))), (v(1), mul(c(2.0), v(0)))];
        let unknowns = [v(0), v(1)];
        assert_eq!(
            tear(&pairs(&eqs), &unknowns, &[false, true], &[]).tearing,
            vec![1]
        );
        assert_eq!(
            tear(&pairs(&eqs), &unknowns, &[true, false], &[]).tearing,
            vec![0]
        );
    }

    #[test]
    fn a_unit_is_evaluated_whole_and_never_torn() {
        // The diode loop: vS = vR + vD + vC (vD), vR = R i (vR), and the
        // unit i = Is (exp(vD / Vt) − 1) (i), reading vD. Unknowns vD vR i
        // (0 1 2); vS vC known (3 4); R (5).
        let exp = |a| Expr::Call(crate::symbolic::Func::Exp, vec![a]);
        let eqs = [
            (v(3), add(add(v(1), v(0)), v(4))),
            (v(1), mul(v(5), v(2))),
            (v(2), exp(v(0))),
        ];
        let unknowns = [v(0), v(1), v(2)];
        let unit = LoopUnit {
            equations: vec![2],
            reads: vec![0],
        };
        let t = tear(&pairs(&eqs), &unknowns, &[false; 3], &[unit]);
        // vD is torn, vR follows from the mesh, the unit gives i, and
        // `vR = R i` is the residual: never the unit's own equation.
        assert_eq!((t.tearing.clone(), t.residuals.clone()), (vec![0], vec![1]));
        assert!(matches!(&t.inner[0], Step::Solved(s) if s.unknown == 1 && s.equation == 0));
        assert_eq!(t.inner[1], Step::Unit(0));
        assert!(!is_linear(&pairs(&eqs), &unknowns, &t));
    }

    #[test]
    fn two_units_feeding_each_other_tear_at_one_of_their_unknowns() {
        // a = sin(b) and b = 2 a, each a unit.
        let eqs = [(v(0), sin(v(1))), (v(1), mul(c(2.0), v(0)))];
        let unknowns = [v(0), v(1)];
        let units = [
            LoopUnit {
                equations: vec![0],
                reads: vec![1],
            },
            LoopUnit {
                equations: vec![1],
                reads: vec![0],
            },
        ];
        let t = tear(&pairs(&eqs), &unknowns, &[false; 2], &units);
        assert_eq!(t.tearing.len(), 1);
        // The unit of the tearing variable gives the residual.
        assert_eq!(t.residuals, t.tearing);
        assert_eq!(t.inner.len(), 2);
    }

    #[test]
    fn a_chain_closed_by_one_equation_tears_at_one_variable() {
        // u1 = u0 + 1, u2 = 2 u1, u3 = u2 - u0, u0 = sin(u3): the best tearing set is {one variable}.
        let eqs = [
            (v(1), add(v(0), c(1.0))),
            (v(2), mul(c(2.0), v(1))),
            (v(3), Expr::bin(BinOp::Sub, v(2), v(0))),
            (v(0), sin(v(3))),
        ];
        let unknowns = [v(0), v(1), v(2), v(3)];
        let t = tear(&pairs(&eqs), &unknowns, &[false; 4], &[]);
        assert_eq!(t.tearing.len(), 1, "{t:?}");
        assert_eq!(t.inner.len(), 3);
        assert!(!is_linear(&pairs(&eqs), &unknowns, &t));
    }

    #[test]
    fn a_bridge_of_five_resistors_tears_at_one_potential() {
        // Unknowns: potentials v1 v2 (0, 1), currents i1..i5 (2..6); source voltage V (var 7, known).
        // i1 = (V - v1)/1, i2 = (V - v2)/2, i3 = v1/3, i4 = v2/4, i5 = (v1 - v2)/5,
        // i1 = i3 + i5, i2 + i5 = i4.
        let d = |a, b| Expr::bin(BinOp::Div, a, b);
        let s = |a, b| Expr::bin(BinOp::Sub, a, b);
        let eqs = [
            (v(2), d(s(v(7), v(0)), c(1.0))),
            (v(3), d(s(v(7), v(1)), c(2.0))),
            (v(4), d(v(0), c(3.0))),
            (v(5), d(v(1), c(4.0))),
            (v(6), d(s(v(0), v(1)), c(5.0))),
            (v(2), add(v(4), v(6))),
            (add(v(3), v(6)), v(5)),
        ];
        let unknowns: Vec<Expr> = (0..7).map(v).collect();
        let t = tear(&pairs(&eqs), &unknowns, &[false; 7], &[]);
        // v1 gives i1, i3, then i5 by the node equation and v2 by R5's.
        assert_eq!(t.tearing, vec![0], "{t:?}");
        assert_eq!(t.residuals, vec![6]);
        assert!(is_linear(&pairs(&eqs), &unknowns, &t));
    }

    #[test]
    fn degrees_of_products_quotients_and_conditions() {
        let leaf = |e: &Expr| (*e == v(0)).then_some(1);
        assert_eq!(affine_degree(&mul(v(0), v(1)), &leaf), Some(1));
        assert_eq!(affine_degree(&mul(v(0), v(0)), &leaf), None);
        assert_eq!(
            affine_degree(&Expr::bin(BinOp::Div, c(1.0), v(0)), &leaf),
            None
        );
        assert_eq!(affine_degree(&sin(v(1)), &leaf), Some(0));
        assert_eq!(affine_degree(&sin(v(0)), &leaf), None);
    }
}
