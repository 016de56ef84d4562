//! Neural networks and other slot implementations for `#[replace_with_ann]`
//! equations.

mod activation;
mod dense;
mod fixed;
mod mlp;
mod physics;
mod prescaled;

pub use activation::Activation;
pub use fixed::FixedMlp;
pub use mlp::{Mlp, MlpError, Scaling};
pub use physics::{Physics, Residual};
pub use prescaled::Prescaled;
