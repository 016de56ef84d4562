//! Expression trees of the flat model and the algebra on them.

#[cfg(test)]
pub(crate) mod build;
pub mod collect;
pub mod cse;
mod differentiate;
mod expr;
mod nesting;
pub mod reverse;
mod solve;

pub use differentiate::{DerivativeRule, path_key, time_derivative};
pub use expr::{BinOp, CmpOp, Cond, Expr, Func};
pub use nesting::{RUSTC_NESTING, rustc_nesting};
pub use solve::solve_for;
