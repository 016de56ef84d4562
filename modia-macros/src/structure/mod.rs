//! Structural analysis: which equation computes which unknown, and in what
//! order. Plain graph algorithms over index lists, unit-tested on published
//! examples.

mod blt;
mod causalize;
mod matching;

pub use causalize::{Block, Causal, causalize};
