//! Short constructors of expressions for the compiler's unit tests.

use super::{BinOp, CmpOp, Cond, Expr, Func};

/// Variable `i`.
pub fn v(i: usize) -> Expr {
    Expr::Var(i)
}

/// The constant `x`.
pub fn c(x: f64) -> Expr {
    Expr::Const(x)
}

/// `a op b` as written (no constant folding, unlike [`Expr::bin`]).
pub fn b(op: BinOp, a: Expr, b: Expr) -> Expr {
    Expr::Bin(op, Box::new(a), Box::new(b))
}

/// The value of `e`, with `leaf` giving the values of its names (`Var`,
/// `Der`, `Param`, `Time`, `Shared`); every operator and built-in function
/// as the runtime computes it in `f64`.
pub fn eval(e: &Expr, leaf: &impl Fn(&Expr) -> f64) -> f64 {
    let r = |e: &Expr| eval(e, leaf);
    match e {
        Expr::Const(c) => *c,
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
            let second = || r(&args[1]);
            match f {
                Func::Sin => a.sin(),
                Func::Cos => a.cos(),
                Func::Tan => a.tan(),
                Func::Asin => a.asin(),
                Func::Acos => a.acos(),
                Func::Atan => a.atan(),
                Func::Atan2 => a.atan2(second()),
                Func::Sinh => a.sinh(),
                Func::Cosh => a.cosh(),
                Func::Tanh => a.tanh(),
                Func::Exp => a.exp(),
                Func::Ln => a.ln(),
                Func::Sqrt => a.sqrt(),
                Func::Abs => a.abs(),
                Func::Sign => {
                    if a > 0.0 {
                        1.0
                    } else if a < 0.0 {
                        -1.0
                    } else {
                        0.0
                    }
                }
                Func::Floor => a.floor(),
                Func::Ceil => a.ceil(),
                // As `modia_runtime::math`: the first on a tie.
                Func::Min => {
                    let b = second();
                    if b < a { b } else { a }
                }
                Func::Max => {
                    let b = second();
                    if b > a { b } else { a }
                }
                Func::Pow => a.powf(second()),
            }
        }
        Expr::If(cond, a, b) => {
            if holds(cond, leaf) {
                r(a)
            } else {
                r(b)
            }
        }
        Expr::User(..) => panic!("user functions are not evaluated in unit tests: {e:?}"),
        leafs => leaf(leafs),
    }
}

/// Whether `cond` holds, its operands evaluated as by [`eval`].
pub fn holds(cond: &Cond, leaf: &impl Fn(&Expr) -> f64) -> bool {
    match cond {
        Cond::Cmp(op, a, b) => {
            let (a, b) = (eval(a, leaf), eval(b, leaf));
            match op {
                CmpOp::Lt => a < b,
                CmpOp::Le => a <= b,
                CmpOp::Gt => a > b,
                CmpOp::Ge => a >= b,
                CmpOp::Eq => a == b,
                CmpOp::Ne => a != b,
            }
        }
        Cond::And(a, b) => holds(a, leaf) && holds(b, leaf),
        Cond::Or(a, b) => holds(a, leaf) || holds(b, leaf),
        Cond::Not(a) => !holds(a, leaf),
    }
}
