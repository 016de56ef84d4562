//! Runtime of modia-rs: what `model!`-generated code implements and calls,
//! and what users simulate models with.

// Lets generated code refer to `::modia_runtime` inside this crate too
// (the component library is written in the modeling language).
extern crate self as modia_runtime;

pub mod ann;
mod autodiff;
pub mod dense;
pub mod error;
pub mod files;
pub mod library;
mod linalg;
pub mod math;
pub mod model;
pub mod nonlinear;
pub mod options;
pub mod parameters;
pub mod scalar;
pub mod sensitivity;
pub mod simulation;
pub mod slots;
pub mod solution;
pub mod solvers;
pub mod structure;
pub mod train;
pub mod trajectory;

#[cfg(test)]
mod test_models;

pub use error::SimError;
pub use model::{Model, ModelError};
pub use modia_macros::model;
pub use options::{ErrorNorm, Options, SaveAt, Solver, Tolerance};
pub use parameters::SavedParameters;
pub use scalar::Scalar;
pub use sensitivity::gradient::{
    CheckpointMse, Direction, Gradient, GradientError, Loss, TrajectorySensitivities, Wrt,
    gradient, gradient_chunked, trajectory_sensitivities,
};
pub use simulation::Simulation;
pub use slots::{Constant, Slot, SlotShape, Slots, Weights};
pub use solution::Solution;
pub use solvers::solve;
pub use structure::{AliasInfo, BlockInfo, BlockKind, EquationInfo, SlotInfo, Structure};
pub use trajectory::{Stats, Trajectory};

/// Dual-number types and traits used by generated code and by users.
pub use num_dual;
