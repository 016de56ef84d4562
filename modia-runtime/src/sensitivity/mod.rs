//! Forward-mode sensitivities through the solvers: Jacobians of a model's
//! right-hand side, and gradients of any loss of a simulated trajectory,
//! by forward mode or by the discrete adjoint.

pub mod adjoint;
pub mod gradient;
pub mod jacobian;
