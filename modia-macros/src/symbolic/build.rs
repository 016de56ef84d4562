//! Short constructors of expressions for the compiler's unit tests.

use super::{BinOp, Expr};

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
