//! Neural networks and other slot implementations for `#[replace_with_ann]`
//! equations.

mod activation;
mod mlp;
mod physics;

pub use activation::Activation;
pub use mlp::{Mlp, Scaling};
pub use physics::{Physics, Residual};
