//! Symbolic differentiation with respect to time, for index reduction.
//!
//! The chain rule over the expression tree; `der(time) = 1`, parameters
//! and constants are constant, both branches of an `if` are differentiated
//! under the same condition. The derivative of a variable comes from the
//! caller (index reduction knows which variable stands for it). A user's
//! function has no derivative rule in the language, so differentiating
//! through one is an error that names it.

use super::expr::{BinOp, Expr, Func};

/// `d e / dt`, with `leaf(x)` the time derivative of a variable leaf `x`
/// ([`Expr::Var`] or [`Expr::Der`]); `Err(path)` names a user function that
/// would have to be differentiated.
pub fn time_derivative(e: &Expr, leaf: &impl Fn(&Expr) -> Expr) -> Result<Expr, syn::Path> {
    let d = |e: &Expr| time_derivative(e, leaf);
    let c = Expr::Const;
    Ok(match e {
        Expr::Const(_) | Expr::Param(_) => c(0.0),
        Expr::Time => c(1.0),
        Expr::Var(_) | Expr::Der(_) => leaf(e),
        Expr::Shared(_) => unreachable!("shared locals appear only in generated code"),
        Expr::Neg(a) => d(a)?.neg(),
        Expr::Bin(op, a, b) => {
            let (a, b) = (&**a, &**b);
            match op {
                BinOp::Add | BinOp::Sub => Expr::bin(*op, d(a)?, d(b)?),
                BinOp::Mul => add(mul(d(a)?, b.clone()), mul(a.clone(), d(b)?)),
                BinOp::Div => sub(
                    div(d(a)?, b.clone()),
                    div(mul(a.clone(), d(b)?), Expr::Powi(Box::new(b.clone()), 2)),
                ),
            }
        }
        Expr::Powi(a, n) => mul(mul(c(f64::from(*n)), Expr::Powi(a.clone(), n - 1)), d(a)?),
        Expr::If(cond, a, b) => Expr::If(cond.clone(), Box::new(d(a)?), Box::new(d(b)?)),
        Expr::User(path, _) => return Err(path.clone()),
        Expr::Call(f, args) => {
            let call = |f: Func, a: &Expr| Expr::Call(f, vec![a.clone()]);
            let a = &args[0];
            let da = d(a)?;
            let one_minus_sq = |a: &Expr| sub(c(1.0), Expr::Powi(Box::new(a.clone()), 2));
            match f {
                Func::Sin => mul(call(Func::Cos, a), da),
                Func::Cos => mul(call(Func::Sin, a).neg(), da),
                Func::Tan => div(da, Expr::Powi(Box::new(call(Func::Cos, a)), 2)),
                Func::Asin => div(da, call(Func::Sqrt, &one_minus_sq(a))),
                Func::Acos => div(da, call(Func::Sqrt, &one_minus_sq(a))).neg(),
                Func::Atan => div(da, add(c(1.0), Expr::Powi(Box::new(a.clone()), 2))),
                Func::Sinh => mul(call(Func::Cosh, a), da),
                Func::Cosh => mul(call(Func::Sinh, a), da),
                Func::Tanh => mul(one_minus_sq(&call(Func::Tanh, a)), da),
                Func::Exp => mul(e.clone(), da),
                Func::Ln => div(da, a.clone()),
                Func::Sqrt => div(da, mul(c(2.0), e.clone())),
                Func::Abs => mul(call(Func::Sign, a), da),
                Func::Sign => c(0.0),
                Func::Atan2 => {
                    // atan2(y, x)' = (x y' − y x') / (x² + y²)
                    let (y, x) = (a, &args[1]);
                    let dx = d(x)?;
                    div(
                        sub(mul(x.clone(), da), mul(y.clone(), dx)),
                        add(
                            Expr::Powi(Box::new(x.clone()), 2),
                            Expr::Powi(Box::new(y.clone()), 2),
                        ),
                    )
                }
                Func::Min | Func::Max => {
                    // The branch that `math::min`/`math::max` take.
                    let op = if *f == Func::Min {
                        super::CmpOp::Lt
                    } else {
                        super::CmpOp::Gt
                    };
                    let b = &args[1];
                    let cond = super::Cond::Cmp(op, b.clone(), a.clone());
                    Expr::If(Box::new(cond), Box::new(d(b)?), Box::new(da))
                }
                Func::Pow => {
                    let b = &args[1];
                    let db = d(b)?;
                    // b·a^(b−1)·a' + a^b·ln(a)·b'
                    let first = mul(
                        mul(
                            b.clone(),
                            Expr::Call(Func::Pow, vec![a.clone(), sub(b.clone(), c(1.0))]),
                        ),
                        da,
                    );
                    let second = mul(mul(e.clone(), call(Func::Ln, a)), db);
                    add(first, second)
                }
            }
        }
    })
}

fn is_zero(e: &Expr) -> bool {
    *e == Expr::Const(0.0)
}

fn add(a: Expr, b: Expr) -> Expr {
    Expr::bin(BinOp::Add, a, b)
}

fn sub(a: Expr, b: Expr) -> Expr {
    Expr::bin(BinOp::Sub, a, b)
}

/// A product, dropping it where a factor is zero.
fn mul(a: Expr, b: Expr) -> Expr {
    if is_zero(&a) || is_zero(&b) {
        Expr::Const(0.0)
    } else {
        Expr::bin(BinOp::Mul, a, b)
    }
}

/// A quotient, zero where the numerator is.
fn div(a: Expr, b: Expr) -> Expr {
    if is_zero(&a) {
        Expr::Const(0.0)
    } else {
        Expr::bin(BinOp::Div, a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Evaluates with variable values `v` (the derivative of `Var(i)` is `Var(i + 10)`).
    fn eval(e: &Expr, v: &[f64], t: f64) -> f64 {
        let r = |e: &Expr| eval(e, v, t);
        match e {
            Expr::Const(c) => *c,
            Expr::Time => t,
            Expr::Var(i) => v[*i],
            Expr::Neg(a) => -r(a),
            Expr::Bin(op, a, b) => {
                let (a, b) = (r(a), r(b));
                match op {
                    BinOp::Add => a + b,
                    BinOp::Sub => a - b,
                    BinOp::Mul => a * b,
                    BinOp::Div => a / b,
                }
            }
            Expr::Powi(a, n) => r(a).powi(*n),
            Expr::Call(f, args) => {
                let a = r(&args[0]);
                match f {
                    Func::Sin => a.sin(),
                    Func::Cos => a.cos(),
                    Func::Exp => a.exp(),
                    Func::Ln => a.ln(),
                    Func::Sqrt => a.sqrt(),
                    Func::Atan2 => a.atan2(r(&args[1])),
                    Func::Pow => a.powf(r(&args[1])),
                    other => panic!("not needed here: {other:?}"),
                }
            }
            other => panic!("not needed here: {other:?}"),
        }
    }

    #[test]
    fn the_chain_rule_agrees_with_finite_differences() {
        // x(t) = sin(t), y(t) = t² + 1, with x' = cos t and y' = 2t as Var(10), Var(11).
        let (x, y) = (Expr::Var(0), Expr::Var(1));
        let call = |f, args: Vec<Expr>| Expr::Call(f, args);
        let exprs = [
            Expr::bin(BinOp::Mul, x.clone(), Expr::Powi(Box::new(y.clone()), 3)),
            Expr::bin(BinOp::Div, call(Func::Sin, vec![x.clone()]), y.clone()),
            call(Func::Atan2, vec![y.clone(), x.clone()]),
            call(Func::Pow, vec![y.clone(), x.clone()]),
            call(
                Func::Sqrt,
                vec![Expr::bin(BinOp::Mul, y.clone(), Expr::Time)],
            ),
            call(Func::Exp, vec![call(Func::Ln, vec![y.clone()])]),
        ];
        let leaf = |e: &Expr| match e {
            Expr::Var(i) => Expr::Var(i + 10),
            _ => unreachable!(),
        };
        let values = |t: f64| {
            let mut v = vec![0.0; 12];
            v[0] = t.sin();
            v[1] = t * t + 1.0;
            v[10] = t.cos();
            v[11] = 2.0 * t;
            v
        };
        let t = 0.7;
        let h = 1e-6;
        for e in &exprs {
            let de = time_derivative(e, &leaf).unwrap();
            let fd = (eval(e, &values(t + h), t + h) - eval(e, &values(t - h), t - h)) / (2.0 * h);
            let got = eval(&de, &values(t), t);
            assert!(
                (got - fd).abs() < 1e-7 * fd.abs().max(1.0),
                "{e:?}: {got} vs {fd}"
            );
        }
    }

    #[test]
    fn constants_vanish_and_user_functions_are_refused() {
        let leaf = |_: &Expr| Expr::Const(0.0);
        let e = Expr::bin(BinOp::Mul, Expr::Param(0), Expr::Time);
        assert_eq!(time_derivative(&e, &leaf).unwrap(), Expr::Param(0));
        let path: syn::Path = syn::parse_str("my::f").unwrap();
        let e = Expr::User(path.clone(), vec![Expr::Var(0)]);
        assert_eq!(time_derivative(&e, &leaf).unwrap_err(), path);
    }
}
