//! Slot implementations that keep the model's own equations.

use crate::Scalar;
use crate::slots::{Slot, Weights};

/// The original equations of the slot: the reference model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Physics {
    /// Inputs of the slot (from its report).
    pub inputs: usize,
    /// Outputs of the slot.
    pub outputs: usize,
}

impl Physics {
    /// The physics of a slot with these input and output counts.
    pub fn new(inputs: usize, outputs: usize) -> Physics {
        Physics { inputs, outputs }
    }
}

impl Slot for Physics {
    fn n_inputs(&self) -> usize {
        self.inputs
    }
    fn n_outputs(&self) -> usize {
        self.outputs
    }
    fn n_weights(&self) -> usize {
        0
    }
    fn needs_physics(&self) -> bool {
        true
    }
    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, _inputs: &[T], _weights: W, _outputs: &mut [T]) {}
}

/// The physics plus a learned correction: `outputs = physics + net(inputs)`,
/// so the network only has to learn the difference.
#[derive(Debug, Clone, PartialEq)]
pub struct Residual<N>(pub N);

impl<N: Slot> Slot for Residual<N> {
    fn n_inputs(&self) -> usize {
        self.0.n_inputs()
    }
    fn n_outputs(&self) -> usize {
        self.0.n_outputs()
    }
    fn n_weights(&self) -> usize {
        self.0.n_weights()
    }
    fn fixed_weights(&self) -> usize {
        self.0.fixed_weights()
    }
    fn needs_physics(&self) -> bool {
        true
    }
    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        let mut correction = arrayvec::ArrayVec::<T, { crate::ann::mlp::MAX_WIDTH }>::new();
        correction.extend(std::iter::repeat_n(T::from(0.0), outputs.len()));
        self.0.eval(inputs, weights, &mut correction);
        for (o, c) in outputs.iter_mut().zip(&correction) {
            *o += *c;
        }
    }
    fn weight_names(&self, slot: &str) -> Vec<String> {
        self.0.weight_names(slot)
    }
    fn absorb_input_map(
        &self,
        weights: &mut [f64],
        from: (&[f64], &[f64]),
        to: (&[f64], &[f64]),
    ) -> bool {
        self.0.absorb_input_map(weights, from, to)
    }
    fn remap_inputs(&self, weights: &mut [f64], offset: &[f64], scale: &[f64]) -> bool {
        self.0.remap_inputs(weights, offset, scale)
    }
    fn initial_weights(&self) -> Vec<f64> {
        self.0.initial_weights()
    }
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        self.0
            .vjp(inputs, weights, outputs_bar, inputs_bar, weights_bar);
    }
}
