//! Structural analysis: which equation computes which unknown, and in what
//! order. Plain graph algorithms over index lists, unit-tested on published
//! examples.

mod blt;
mod causalize;
mod index_reduction;
mod matching;
mod pantelides;
mod state_selection;
mod tearing;

pub use causalize::{Block, Causal, Torn, causalize};
