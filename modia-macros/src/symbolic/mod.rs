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
#[cfg(test)]
pub use nesting::IF_SPINE;
pub use nesting::{IfSpine, RUSTC_NESTING, if_spine, rustc_nesting};
pub use solve::solve_for;
