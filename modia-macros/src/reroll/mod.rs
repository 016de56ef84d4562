//! Re-rolling: the sorted straight-line code of a large model, given back
//! as loops where it is regular.
//!
//! Structural analysis runs on the scalarised system (Modelica's
//! semantics), so a for-equation over `N` sections leaves `N` assignments
//! that differ only in the array positions they read and write. Code of
//! that size takes rustc and LLVM minutes to build. This pass finds such
//! assignments and plans them as loops, so that the generated code grows
//! with the number of distinct equations, not with `N`:
//!
//! 1. [`runs`]: statements of one shape (a key) whose positions are affine
//!    in a counter, `start + stride · c`, form runs;
//! 2. [`order`]: the runs and the remaining statements in an order that
//!    respects every dependency, each run a loop run forwards or backwards.
//!
//! Both are plain functions over positions; codegen (`codegen/rolled.rs`)
//! builds the rows from the causalized model and emits the loops.

pub mod order;
pub mod runs;

/// The array that a position indexes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Space {
    /// The state vector.
    States,
    /// The parameter vector.
    Params,
    /// The computed values (algebraic variables and state derivatives).
    Values,
    /// The output vector of `observe` or of `derivatives`.
    Out,
}

/// A position in one of the arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Place {
    /// The array.
    pub space: Space,
    /// The position in it.
    pub pos: usize,
}

/// One straight-line statement, as re-rolling sees it.
#[derive(Debug, Clone)]
pub struct Row {
    /// Equal for statements of one shape: the same expression up to the
    /// positions it reads and writes, in the same arrays.
    pub key: String,
    /// The places it writes, then those it reads, in a fixed order for its
    /// shape (the first is the one it writes).
    pub places: Vec<Place>,
}
