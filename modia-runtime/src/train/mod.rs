//! Training parameters (typically the weights of ANN slots) on
//! trajectories: the Adam optimiser and the growing-horizon scheme of the
//! grey-box paper, with gradients from [`crate::sensitivity::gradient`].
//!
//! A growing horizon fits the first few checkpoints of a trajectory, then
//! adds one checkpoint at a time, each stage starting from the parameters
//! the last one reached, so that the optimiser never faces the whole,
//! badly conditioned long-horizon loss from a random start.

mod adam;
mod horizon;

pub use adam::Adam;
pub use horizon::{GrowingHorizon, Iteration, Setup, Stage, TrainError, Training, train};
