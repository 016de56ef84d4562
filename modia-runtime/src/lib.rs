//! Runtime of modia-rs: what `model!`-generated code implements and calls,
//! and what users simulate models with.

// Lets generated code refer to `::modia_runtime` inside this crate too
// (the component library is written in the modeling language).
extern crate self as modia_runtime;

pub mod math;
pub mod model;
pub mod scalar;
pub mod slots;
pub mod structure;

pub use model::{Model, ModelError};
pub use modia_macros::model;
pub use scalar::Scalar;
pub use slots::Slots;
pub use structure::{BlockInfo, EquationInfo, Structure};

/// Dual-number types and traits used by generated code and by users.
pub use num_dual;
