//! Replaceable parts of a model: the values supplied for `#[replace_with_ann]`
//! equations.
//!
//! A model without tagged equations ignores its slots; `&()` is the slot set
//! that evaluates every slot with the model's own physics.

use crate::Scalar;

/// The set of slot implementations passed to a model's `derivatives`.
pub trait Slots {
    /// Evaluates slot number `slot` on `inputs` with its `weights`, writing
    /// `outputs`. Returns `false` if this set leaves the slot to the model's
    /// original equations.
    fn eval<T: Scalar>(&self, slot: usize, inputs: &[T], weights: &[T], outputs: &mut [T]) -> bool;
}

/// Every slot is computed by the original physics.
impl Slots for () {
    #[inline]
    fn eval<T: Scalar>(
        &self,
        _slot: usize,
        _inputs: &[T],
        _weights: &[T],
        _outputs: &mut [T],
    ) -> bool {
        false
    }
}
