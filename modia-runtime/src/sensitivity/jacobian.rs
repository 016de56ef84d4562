//! Jacobians of a model's right-hand side from dual numbers, for users:
//! `∂f/∂x`, `∂f/∂p` and `∂f/∂t` at one point. They live with the other
//! forward-mode building blocks below the solvers (the Rosenbrock methods
//! use them every step); see [`state_jacobian`].

pub use crate::autodiff::jacobian::{parameter_jacobian, state_jacobian, time_derivative};
