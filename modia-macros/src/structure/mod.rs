//! Structural analysis: which equation computes which unknown, and in what
//! order. Plain graph algorithms over index lists, unit-tested on published
//! examples.

mod blt;
mod cancel;
mod causalize;
mod index_reduction;
mod initial;
mod linear_rank;
mod matching;
mod pantelides;
mod state_selection;
mod tearing;
mod units;

pub use blt::strongly_connected_components;
#[cfg(test)]
pub use causalize::torn_blocks;
pub use causalize::{Block, Causal, Inner, Torn, causalize};
pub use initial::{Start, initial_starts};
pub use units::Unit;
