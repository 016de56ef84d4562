//! Sensitivities through the solvers, from one entry point: a
//! [`SensitivityProblem`] built from a [`Simulation`](crate::Simulation)
//! gives gradients of losses ([`SensitivityProblem::gradient`], by forward
//! mode or the discrete adjoint, [`Method`]), sensitivities of the whole
//! trajectory and Jacobians of the right-hand side.
//!
//! Layers: `wrt` (what to differentiate with respect to) and `loss` (what
//! to differentiate) at the bottom; `gradient` (results and errors); the
//! methods (`forward`, [`adjoint`]) and [`jacobian`] below `problem`,
//! which chooses between them.

pub mod adjoint;
mod forward;
mod gradient;
pub mod jacobian;
mod loss;
mod observed;
mod problem;
mod wrt;

pub use forward::GROWTH_BOUND;
pub use gradient::{Gradient, GradientError, TrajectorySensitivities};
pub use loss::{CheckpointMse, FinalValue, Loss, LossContext};
pub(crate) use problem::ProblemValues;
pub use problem::{Method, SensitivityProblem};
pub use wrt::{Direction, Wrt};
