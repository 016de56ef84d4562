//! Symbolic differentiation with respect to time, for index reduction.
//!
//! The chain rule over the expression tree; `der(time) = 1`, parameters
//! and constants are constant, both branches of an `if` are differentiated
//! under the same condition. The derivative of a variable comes from the
//! caller (index reduction knows which variable stands for it). A user's
//! function is differentiated by the chain rule over the partial
//! derivatives of its `derivative f(a, b) = [..];` rule; differentiating
//! through one without a rule is an error that names it.

use super::expr::{BinOp, Cond, Expr, Func};
use quote::ToTokens;

/// The derivative rule of a user function: `partials[i]` is `∂f/∂aᵢ`, an
/// expression in which `Var(j)` stands for argument `j`.
#[derive(Debug, Clone, PartialEq)]
pub struct DerivativeRule {
    /// The function, as models call it.
    pub func: syn::Path,
    /// One partial derivative per argument.
    pub partials: Vec<Expr>,
}

impl DerivativeRule {
    /// Whether this is the rule of a call of `path` with `arity` arguments.
    pub fn applies_to(&self, path: &syn::Path, arity: usize) -> bool {
        self.partials.len() == arity && path_key(&self.func) == path_key(path)
    }
}

/// A function path as text, without spaces.
pub fn path_key(path: &syn::Path) -> String {
    path.to_token_stream().to_string().replace(' ', "")
}

/// `d e / dt`, with `leaf(x)` the time derivative of a variable leaf `x`
/// ([`Expr::Var`] or [`Expr::Der`]) and `rules` the derivative rules of
/// user functions; `Err(path)` names a user function without a rule that
/// would have to be differentiated.
pub fn time_derivative(
    e: &Expr,
    leaf: &impl Fn(&Expr) -> Expr,
    rules: &[DerivativeRule],
) -> Result<Expr, syn::Path> {
    crate::stack::deep(|| derivative_of(e, leaf, rules))
}

fn derivative_of(
    e: &Expr,
    leaf: &impl Fn(&Expr) -> Expr,
    rules: &[DerivativeRule],
) -> Result<Expr, syn::Path> {
    let d = |e: &Expr| time_derivative(e, leaf, rules);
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
        Expr::Powi(a, n) => {
            let lower = match n - 1 {
                0 => c(1.0),
                1 => (**a).clone(),
                k => Expr::Powi(a.clone(), k),
            };
            mul(mul(c(f64::from(*n)), lower), d(a)?)
        }
        Expr::If(cond, a, b) => Expr::If(cond.clone(), Box::new(d(a)?), Box::new(d(b)?)),
        Expr::User(path, args) => {
            // The chain rule: Σᵢ ∂f/∂aᵢ(args) · aᵢ'.
            let Some(rule) = rules.iter().find(|r| r.applies_to(path, args.len())) else {
                return Err(path.clone());
            };
            let mut sum = c(0.0);
            for (partial, a) in rule.partials.iter().zip(args) {
                sum = add(sum, mul(substitute(partial, args), d(a)?));
            }
            sum
        }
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
                // Piecewise constant: their jumps are events.
                Func::Sign | Func::Floor | Func::Ceil => c(0.0),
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

/// `e` with `Var(j)` replaced by `args[j]`.
fn substitute(e: &Expr, args: &[Expr]) -> Expr {
    let s = |e: &Expr| substitute(e, args);
    let b = |e: &Expr| Box::new(s(e));
    match e {
        Expr::Var(j) => args[*j].clone(),
        Expr::Const(_) | Expr::Time | Expr::Param(_) | Expr::Der(_) | Expr::Shared(_) => e.clone(),
        Expr::Neg(a) => s(a).neg(),
        Expr::Bin(op, x, y) => Expr::bin(*op, s(x), s(y)),
        Expr::Powi(a, n) => Expr::Powi(b(a), *n),
        Expr::Call(f, xs) => Expr::Call(*f, xs.iter().map(s).collect()),
        Expr::User(p, xs) => Expr::User(p.clone(), xs.iter().map(s).collect()),
        Expr::If(cond, x, y) => Expr::If(Box::new(substitute_cond(cond, args)), b(x), b(y)),
    }
}

fn substitute_cond(cond: &Cond, args: &[Expr]) -> Cond {
    let s = |c: &Cond| Box::new(substitute_cond(c, args));
    match cond {
        Cond::Cmp(op, x, y) => Cond::Cmp(*op, substitute(x, args), substitute(y, args)),
        Cond::And(x, y) => Cond::And(s(x), s(y)),
        Cond::Or(x, y) => Cond::Or(s(x), s(y)),
        Cond::Not(x) => Cond::Not(s(x)),
    }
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
        crate::symbolic::build::eval(e, &|leaf| match leaf {
            Expr::Time => t,
            Expr::Var(i) => v[*i],
            other => panic!("not needed here: {other:?}"),
        })
    }

    /// `d(x²)/dt` is `2·x·x'`, and `d(x)/dt` of `powi(x, 1)` is `x'`: no
    /// `powi(x, 1)` or `powi(x, 0)` in what index reduction prints.
    #[test]
    fn derivatives_of_low_powers_are_simplified() {
        let leaf = |e: &Expr| match e {
            Expr::Var(i) => Expr::Der(*i),
            _ => unreachable!(),
        };
        let square = time_derivative(&Expr::Powi(Box::new(Expr::Var(0)), 2), &leaf, &[]).unwrap();
        let low = |e: &Expr| matches!(e, Expr::Powi(_, 0 | 1));
        assert!(!square.any(&low), "{square:?}");
        let at = |e: &Expr| match e {
            Expr::Var(0) => 3.0,
            Expr::Der(0) => 5.0,
            other => panic!("{other:?}"),
        };
        assert_eq!(crate::symbolic::build::eval(&square, &at), 30.0);
        let first = time_derivative(&Expr::Powi(Box::new(Expr::Var(0)), 1), &leaf, &[]).unwrap();
        assert!(!first.any(&low), "{first:?}");
        assert_eq!(crate::symbolic::build::eval(&first, &at), 5.0);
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
            let de = time_derivative(e, &leaf, &[]).unwrap();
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
        assert_eq!(time_derivative(&e, &leaf, &[]).unwrap(), Expr::Param(0));
        let path: syn::Path = syn::parse_str("my::f").unwrap();
        let e = Expr::User(path.clone(), vec![Expr::Var(0)]);
        assert_eq!(time_derivative(&e, &leaf, &[]).unwrap_err(), path);
        // A rule of another function, or of `f` with another arity, does not apply.
        let other = DerivativeRule {
            func: syn::parse_str("g").unwrap(),
            partials: vec![Expr::Const(1.0)],
        };
        let binary = DerivativeRule {
            func: path.clone(),
            partials: vec![Expr::Const(1.0), Expr::Const(1.0)],
        };
        assert_eq!(
            time_derivative(&e, &leaf, &[other, binary]).unwrap_err(),
            path
        );
    }

    #[test]
    fn user_functions_follow_the_chain_rule_over_their_partials() {
        // len(a, b) = sqrt(a² + b²) with the rule [a / len(a, b), b / len(a, b)],
        // applied to len(x, y·t): the derivative (twice, through the rule
        // itself) agrees with finite differences of the built-in form.
        let len: syn::Path = syn::parse_str("len").unwrap();
        let user = |a: Expr, b: Expr| Expr::User(len.clone(), vec![a, b]);
        let rule = DerivativeRule {
            func: len.clone(),
            partials: vec![
                Expr::bin(BinOp::Div, Expr::Var(0), user(Expr::Var(0), Expr::Var(1))),
                Expr::bin(BinOp::Div, Expr::Var(1), user(Expr::Var(0), Expr::Var(1))),
            ],
        };
        let (x, y) = (Expr::Var(0), Expr::Var(1));
        let e = user(x, Expr::bin(BinOp::Mul, y, Expr::Time));
        // x(t) = sin t, y(t) = t² + 1; first derivatives are Var(10), Var(11),
        // second derivatives Var(20), Var(21).
        let leaf = |e: &Expr| match e {
            Expr::Var(i) => Expr::Var(i + 10),
            _ => unreachable!(),
        };
        let d1 = time_derivative(&e, &leaf, std::slice::from_ref(&rule)).unwrap();
        let d2 = time_derivative(&d1, &leaf, std::slice::from_ref(&rule)).unwrap();
        // Evaluates a `len` call as the function it stands for.
        fn with_len(e: &Expr) -> Expr {
            let w = |e: &Expr| Box::new(with_len(e));
            match e {
                Expr::User(_, args) => Expr::Call(
                    Func::Sqrt,
                    vec![Expr::bin(
                        BinOp::Add,
                        Expr::Powi(w(&args[0]), 2),
                        Expr::Powi(w(&args[1]), 2),
                    )],
                ),
                Expr::Bin(op, a, b) => Expr::Bin(*op, w(a), w(b)),
                Expr::Neg(a) => Expr::Neg(w(a)),
                Expr::Powi(a, n) => Expr::Powi(w(a), *n),
                Expr::Call(f, args) => Expr::Call(*f, args.iter().map(with_len).collect()),
                other => other.clone(),
            }
        }
        let values = |t: f64| {
            let mut v = vec![0.0; 22];
            v[0] = t.sin();
            v[1] = t * t + 1.0;
            v[10] = t.cos();
            v[11] = 2.0 * t;
            v[20] = -t.sin();
            v[21] = 2.0;
            v
        };
        let at = |e: &Expr, t: f64| eval(&with_len(e), &values(t), t);
        let (t, h) = (0.7, 1e-5);
        let fd1 = (at(&e, t + h) - at(&e, t - h)) / (2.0 * h);
        let fd2 = (at(&e, t + h) - 2.0 * at(&e, t) + at(&e, t - h)) / (h * h);
        assert!((at(&d1, t) - fd1).abs() < 1e-7, "{} vs {fd1}", at(&d1, t));
        assert!((at(&d2, t) - fd2).abs() < 1e-4, "{} vs {fd2}", at(&d2, t));
    }
}
