//! Expression trees of the flat model and the algebra on them.

pub mod cse;
mod expr;
mod solve;

pub use expr::{BinOp, CmpOp, Cond, Expr, Func};
pub use solve::{SolveError, solve_for};
