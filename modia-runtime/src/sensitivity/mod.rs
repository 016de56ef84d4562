//! Forward-mode sensitivities through the solvers: Jacobians of a model's
//! right-hand side, and gradients of any loss of a simulated trajectory.

pub mod gradient;
pub mod jacobian;
