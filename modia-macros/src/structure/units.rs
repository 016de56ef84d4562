//! Units: groups of equations that are evaluated as a whole, as the
//! equations of an ANN slot are (by their physics or by a network, chosen
//! at run time). Sorting keeps a unit's equations in one block, and tearing
//! never splits it; inside the unit its equations are solved one after
//! another for the unknowns the matching gave them.

use crate::symbolic::{Expr, solve_for};

/// A group of equations evaluated as a whole.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unit {
    /// Its equations (flat indices).
    pub equations: Vec<usize>,
    /// Variables it reads besides those its equations contain (the given
    /// inputs of a slot, which a network reads in place of the equations).
    pub reads: Vec<usize>,
}

/// Why a unit's equations cannot be solved one after another.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OrderError {
    /// These equations (indices into the unit's list) need each other's
    /// unknowns: the unit's physics would be an algebraic loop itself.
    Cycle(Vec<usize>),
    /// This equation cannot be solved symbolically for its unknown.
    Unsolvable(usize),
}

/// The order in which a unit's equations, `equations[i]` solved for
/// `unknowns[i]`, compute their unknowns from everything else: indices
/// into the unit's list with each solution.
pub fn internal_order(
    equations: &[(&Expr, &Expr)],
    unknowns: &[Expr],
) -> Result<Vec<(usize, Expr)>, OrderError> {
    let reads = |i: usize, j: usize| {
        let (l, r) = equations[i];
        i != j && (l.any(&|s| *s == unknowns[j]) || r.any(&|s| *s == unknowns[j]))
    };
    let n = equations.len();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let Some(i) = (0..n).find(|&i| !done[i] && (0..n).all(|j| done[j] || !reads(i, j))) else {
            return Err(OrderError::Cycle((0..n).filter(|&i| !done[i]).collect()));
        };
        let (l, r) = equations[i];
        let solution = solve_for(l, r, &unknowns[i]).map_err(|_| OrderError::Unsolvable(i))?;
        done[i] = true;
        order.push((i, solution));
    }
    Ok(order)
}

/// Adds the edges that keep each unit in one strongly connected component
/// to the dependency graph of the equations (`successors[e]`: the equations
/// that `e` needs first): a ring through its equations, and from each of
/// them to the equations computing the unit's extra reads.
pub fn link_units(
    successors: &mut [Vec<usize>],
    units: &[Unit],
    equation_of: impl Fn(usize) -> Option<usize>,
) {
    for unit in units {
        let extra: Vec<usize> = unit.reads.iter().filter_map(|&v| equation_of(v)).collect();
        for (k, &e) in unit.equations.iter().enumerate() {
            let next = unit.equations[(k + 1) % unit.equations.len()];
            for d in extra.iter().copied().chain((next != e).then_some(next)) {
                if !successors[e].contains(&d) {
                    successors[e].push(d);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::BinOp;
    use crate::symbolic::build::v;

    #[test]
    fn orders_the_equations_by_what_they_read() {
        // b = 2 a; a = x (x known): a first.
        let eqs = [
            (v(1), Expr::bin(BinOp::Mul, Expr::Const(2.0), v(0))),
            (v(0), v(2)),
        ];
        let pairs: Vec<(&Expr, &Expr)> = eqs.iter().map(|(l, r)| (l, r)).collect();
        let order = internal_order(&pairs, &[v(1), v(0)]).unwrap();
        assert_eq!(order.iter().map(|(i, _)| *i).collect::<Vec<_>>(), [1, 0]);
    }

    #[test]
    fn reports_a_loop_among_the_units_equations() {
        // a = b + x; b = 2 a.
        let eqs = [
            (v(0), Expr::bin(BinOp::Add, v(1), v(2))),
            (v(1), Expr::bin(BinOp::Mul, Expr::Const(2.0), v(0))),
        ];
        let pairs: Vec<(&Expr, &Expr)> = eqs.iter().map(|(l, r)| (l, r)).collect();
        assert_eq!(
            internal_order(&pairs, &[v(0), v(1)]),
            Err(OrderError::Cycle(vec![0, 1]))
        );
    }

    #[test]
    fn links_a_unit_into_one_component() {
        // Equations 0 and 2 form a unit reading variable 7 (computed by 1).
        let mut successors = vec![vec![], vec![], vec![]];
        let unit = Unit {
            equations: vec![0, 2],
            reads: vec![7, 8],
        };
        link_units(&mut successors, &[unit], |v| (v == 7).then_some(1));
        assert_eq!(successors, vec![vec![1, 2], vec![], vec![1, 0]]);
        let components = super::super::blt::strongly_connected_components(&successors);
        assert!(components.iter().any(|c| {
            let mut c = c.clone();
            c.sort();
            c == [0, 2]
        }));
    }
}
