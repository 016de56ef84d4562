//! What the code that `model!` generates calls, and nothing a user needs:
//! the built-in functions of the language, the checks that turn the
//! runtime's slices into the fixed-size arrays of a model, the `init`
//! check and the torn-loop solvers. Hidden from the documentation and
//! outside the stability of the public API, as `serde`'s `__private`:
//! generated code reaches these by path (`::modia_runtime::__private::sin`),
//! so it needs no imports in the user's scope.

pub use crate::math::*;
pub use crate::model::{
    check_init, fixed, fixed_mut, split_parameters, split_parameters_mut, zeros,
};
pub use crate::nonlinear::{TornBlock, solve_linear, solve_nonlinear, torn_vjp};
pub use num_dual::Dual64;
