//! Solving one equation symbolically for one unknown that appears linearly.

use super::expr::{BinOp, Expr};

/// Why an equation could not be solved for its unknown.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SolveError {
    /// The unknown does not occur in the equation.
    Absent,
    /// The unknown occurs nonlinearly (in a function, a product with
    /// itself, a denominator or a condition).
    Nonlinear,
}

/// Solves `lhs = rhs` for `unknown` (an [`Expr::Var`] or [`Expr::Der`]).
///
/// Terms are moved across the equals sign one at a time, so
/// `T*der(x) + x = 2` gives `der(x) = (2 - x)/T`; where the unknown occurs
/// in several terms its coefficients are collected.
pub fn solve_for(lhs: &Expr, rhs: &Expr, unknown: &Expr) -> Result<Expr, SolveError> {
    let has = |e: &Expr| e.any(&|s| s == unknown);
    match (has(lhs), has(rhs)) {
        (false, false) => Err(SolveError::Absent),
        (true, false) => isolate(lhs, rhs.clone(), unknown),
        (false, true) => isolate(rhs, lhs.clone(), unknown),
        (true, true) => isolate(
            &Expr::bin(BinOp::Sub, lhs.clone(), rhs.clone()),
            Expr::Const(0.0),
            unknown,
        ),
    }
}

/// Solves `side = other` for `unknown`, where `unknown` occurs in `side` only.
fn isolate(side: &Expr, other: Expr, unknown: &Expr) -> Result<Expr, SolveError> {
    crate::stack::deep(|| isolate_one(side, other, unknown))
}

fn isolate_one(side: &Expr, other: Expr, unknown: &Expr) -> Result<Expr, SolveError> {
    if side == unknown {
        return Ok(other);
    }
    let has = |e: &Expr| e.any(&|s| s == unknown);
    match side {
        Expr::Neg(a) => isolate(a, other.neg(), unknown),
        Expr::Bin(op, a, b) => {
            let (ha, hb) = (has(a), has(b));
            match (op, ha, hb) {
                (BinOp::Add, true, false) => {
                    isolate(a, Expr::bin(BinOp::Sub, other, (**b).clone()), unknown)
                }
                (BinOp::Add, false, true) => {
                    isolate(b, Expr::bin(BinOp::Sub, other, (**a).clone()), unknown)
                }
                (BinOp::Sub, true, false) => {
                    isolate(a, Expr::bin(BinOp::Add, other, (**b).clone()), unknown)
                }
                (BinOp::Sub, false, true) => {
                    isolate(b, Expr::bin(BinOp::Sub, (**a).clone(), other), unknown)
                }
                (BinOp::Mul, true, false) => {
                    isolate(a, Expr::bin(BinOp::Div, other, (**b).clone()), unknown)
                }
                (BinOp::Mul, false, true) => {
                    isolate(b, Expr::bin(BinOp::Div, other, (**a).clone()), unknown)
                }
                (BinOp::Div, true, false) => {
                    isolate(a, Expr::bin(BinOp::Mul, other, (**b).clone()), unknown)
                }
                (BinOp::Add | BinOp::Sub, true, true) => {
                    let (coeff, rest) = linear(side, unknown).ok_or(SolveError::Nonlinear)?;
                    Ok(Expr::bin(
                        BinOp::Div,
                        Expr::bin(BinOp::Sub, other, rest),
                        coeff,
                    ))
                }
                _ => Err(SolveError::Nonlinear),
            }
        }
        _ => Err(SolveError::Nonlinear),
    }
}

/// Splits `e` into `coeff * unknown + rest` with neither part containing
/// `unknown`, if `e` is linear in it.
fn linear(e: &Expr, unknown: &Expr) -> Option<(Expr, Expr)> {
    crate::stack::deep(|| linear_one(e, unknown))
}

fn linear_one(e: &Expr, unknown: &Expr) -> Option<(Expr, Expr)> {
    if e == unknown {
        return Some((Expr::Const(1.0), Expr::Const(0.0)));
    }
    if !e.any(&|s| s == unknown) {
        return Some((Expr::Const(0.0), e.clone()));
    }
    match e {
        Expr::Neg(a) => linear(a, unknown).map(|(c, r)| (c.neg(), r.neg())),
        Expr::Bin(op @ (BinOp::Add | BinOp::Sub), a, b) => {
            let (ca, ra) = linear(a, unknown)?;
            let (cb, rb) = linear(b, unknown)?;
            Some((Expr::bin(*op, ca, cb), Expr::bin(*op, ra, rb)))
        }
        Expr::Bin(BinOp::Mul, a, b) => {
            let (ca, ra) = linear(a, unknown)?;
            let (cb, rb) = linear(b, unknown)?;
            match (ca == Expr::Const(0.0), cb == Expr::Const(0.0)) {
                (true, false) => Some((
                    Expr::bin(BinOp::Mul, ra.clone(), cb),
                    Expr::bin(BinOp::Mul, ra, rb),
                )),
                (false, true) => Some((
                    Expr::bin(BinOp::Mul, ca, rb.clone()),
                    Expr::bin(BinOp::Mul, ra, rb),
                )),
                _ => None,
            }
        }
        Expr::Bin(BinOp::Div, a, b) if !b.any(&|s| s == unknown) => {
            let (ca, ra) = linear(a, unknown)?;
            Some((
                Expr::bin(BinOp::Div, ca, (**b).clone()),
                Expr::bin(BinOp::Div, ra, (**b).clone()),
            ))
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::Func;
    use crate::symbolic::build::{b, c, v};

    /// Evaluates an expression with variable values `v`, derivative values `d`
    /// and parameter values `p`.
    fn eval(e: &Expr, v: &[f64], d: &[f64], p: &[f64]) -> f64 {
        crate::symbolic::build::eval(e, &|leaf| match leaf {
            Expr::Var(i) => v[*i],
            Expr::Der(i) => d[*i],
            Expr::Param(i) => p[*i],
            other => panic!("not needed in these tests: {other:?}"),
        })
    }

    #[test]
    fn moves_terms_across_for_a_state_derivative() {
        // T*der(x) + x = 2  →  der(x) = (2 - x)/T
        let lhs = b(
            BinOp::Add,
            b(BinOp::Mul, Expr::Param(0), Expr::Der(0)),
            v(0),
        );
        let sol = solve_for(&lhs, &c(2.0), &Expr::Der(0)).unwrap();
        assert_eq!(
            sol,
            b(BinOp::Div, b(BinOp::Sub, c(2.0), v(0)), Expr::Param(0))
        );
    }

    #[test]
    fn solves_an_unknown_on_the_right_and_in_a_denominator_free_quotient() {
        // 0 = a/2 - sin(b)  for a  →  a = (0 + sin b) * 2, checked numerically.
        let rhs = b(
            BinOp::Sub,
            b(BinOp::Div, v(0), c(2.0)),
            Expr::Call(Func::Sin, vec![v(1)]),
        );
        let sol = solve_for(&c(0.0), &rhs, &v(0)).unwrap();
        let b_val = 0.7f64;
        assert!((eval(&sol, &[0.0, b_val], &[], &[]) - 2.0 * b_val.sin()).abs() < 1e-15);
    }

    #[test]
    fn collects_coefficients_when_the_unknown_occurs_twice() {
        // 3*y + y*p - 4 = y - 1  ⇒  y (2 + p) = 3
        let lhs = b(
            BinOp::Sub,
            b(
                BinOp::Add,
                b(BinOp::Mul, c(3.0), v(0)),
                b(BinOp::Mul, v(0), Expr::Param(0)),
            ),
            c(4.0),
        );
        let rhs = b(BinOp::Sub, v(0), c(1.0));
        let sol = solve_for(&lhs, &rhs, &v(0)).unwrap();
        let p = 0.5;
        assert!((eval(&sol, &[123.0], &[], &[p]) - 3.0 / (2.0 + p)).abs() < 1e-14);
    }

    #[test]
    fn refuses_nonlinear_occurrences() {
        let sin_y = Expr::Call(Func::Sin, vec![v(0)]);
        assert_eq!(
            solve_for(&sin_y, &c(0.5), &v(0)),
            Err(SolveError::Nonlinear)
        );
        let y_sq = b(BinOp::Mul, v(0), v(0));
        assert_eq!(solve_for(&y_sq, &c(2.0), &v(0)), Err(SolveError::Nonlinear));
        let inv = b(BinOp::Div, c(1.0), v(0));
        assert_eq!(solve_for(&inv, &c(2.0), &v(0)), Err(SolveError::Nonlinear));
        assert_eq!(solve_for(&v(1), &c(2.0), &v(0)), Err(SolveError::Absent));
    }
}
