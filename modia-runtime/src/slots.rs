//! Replaceable parts of a model: what computes the equations tagged
//! `#[replace_with_ann(slot)]`.
//!
//! The compiler reports, per slot, its inputs and outputs
//! ([`crate::SlotInfo`]). At run time a [`Slots`] set supplies one
//! implementation per slot: [`crate::ann::Physics`] (the original
//! equations), [`crate::ann::Mlp`] (a dense network), [`crate::ann::Residual`]
//! (physics plus a network), or a user's own [`Slot`]. The slot weights are
//! the tail of the model's flat parameter vector, after the physical
//! parameters, slot after slot.

use crate::Scalar;

/// One replaceable part: a function from the slot's inputs (and its
/// weights) to its outputs.
pub trait Slot {
    /// Number of inputs this implementation takes.
    fn n_inputs(&self) -> usize;
    /// Number of outputs it produces.
    fn n_outputs(&self) -> usize;
    /// Number of trainable weights.
    fn n_weights(&self) -> usize;
    /// Whether the model must evaluate the original equations first; their
    /// results are in `outputs` when [`Slot::eval`] is called.
    fn needs_physics(&self) -> bool;
    /// Computes the outputs. On entry `outputs` holds the physics' values if
    /// [`Slot::needs_physics`], zeros otherwise.
    fn eval<T: Scalar>(&self, inputs: &[T], weights: &[T], outputs: &mut [T]);
    /// Names of the weights, each prefixed by `slot` (e.g. `fxz.layer1.weight[3,2]`).
    fn weight_names(&self, slot: &str) -> Vec<String> {
        (0..self.n_weights())
            .map(|i| format!("{slot}.w[{}]", i + 1))
            .collect()
    }
    /// The weights to start from (e.g. Glorot-uniform for a network).
    fn initial_weights(&self) -> Vec<f64> {
        vec![0.0; self.n_weights()]
    }
}

/// The slot implementations of a model, indexed like the model's
/// [`crate::Structure::slots`]. Generated code calls it; users pass `&()`
/// (every slot by physics), a tuple of [`Slot`]s, or their own set.
pub trait Slots {
    /// Number of slots in the set (`None`: any number, all by physics).
    fn len(&self) -> Option<usize>;
    /// Whether the set has no slots.
    fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }
    /// The slot implementation `slot` as a description, for checks.
    fn shape(&self, slot: usize) -> Option<SlotShape>;
    /// Whether slot `slot` needs the original equations evaluated first.
    fn needs_physics(&self, slot: usize) -> bool;
    /// Evaluates slot `slot`; `weights` is the whole weight tail of the
    /// parameter vector (the set knows where each slot's part starts).
    fn eval<T: Scalar>(&self, slot: usize, inputs: &[T], weights: &[T], outputs: &mut [T]);
    /// Total number of weights of all slots.
    fn weight_count(&self) -> usize;
    /// Names of all weights, given the slot names of the model.
    fn weight_names(&self, slot_names: &[&str]) -> Vec<String>;
    /// All initial weights, concatenated.
    fn initial_weights(&self) -> Vec<f64>;
}

/// Input, output and weight counts of one slot implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlotShape {
    /// Inputs taken.
    pub inputs: usize,
    /// Outputs produced.
    pub outputs: usize,
    /// Trainable weights.
    pub weights: usize,
}

/// Every slot is computed by the original physics.
impl Slots for () {
    fn len(&self) -> Option<usize> {
        None
    }
    fn shape(&self, _slot: usize) -> Option<SlotShape> {
        None
    }
    #[inline]
    fn needs_physics(&self, _slot: usize) -> bool {
        true
    }
    #[inline]
    fn eval<T: Scalar>(&self, _slot: usize, _inputs: &[T], _weights: &[T], _outputs: &mut [T]) {}
    fn weight_count(&self) -> usize {
        0
    }
    fn weight_names(&self, _slot_names: &[&str]) -> Vec<String> {
        Vec::new()
    }
    fn initial_weights(&self) -> Vec<f64> {
        Vec::new()
    }
}

fn shape_of<A: Slot>(a: &A) -> SlotShape {
    SlotShape {
        inputs: a.n_inputs(),
        outputs: a.n_outputs(),
        weights: a.n_weights(),
    }
}

/// Slot sets as tuples, one element per slot of the model, in its order.
macro_rules! tuple_slots {
    ($len:expr; $($k:tt $t:ident),+) => {
        impl<$($t: Slot),+> Slots for ($($t,)+) {
            fn len(&self) -> Option<usize> {
                Some($len)
            }
            fn shape(&self, slot: usize) -> Option<SlotShape> {
                match slot {
                    $($k => Some(shape_of(&self.$k)),)+
                    _ => None,
                }
            }
            #[inline]
            fn needs_physics(&self, slot: usize) -> bool {
                match slot {
                    $($k => self.$k.needs_physics(),)+
                    _ => true,
                }
            }
            #[inline]
            fn eval<T: Scalar>(&self, slot: usize, inputs: &[T], weights: &[T], outputs: &mut [T]) {
                let mut start = 0;
                $(
                    let n = self.$k.n_weights();
                    if slot == $k {
                        return self.$k.eval(inputs, &weights[start..start + n], outputs);
                    }
                    start += n;
                )+
                let _ = start;
            }
            fn weight_count(&self) -> usize {
                0 $(+ self.$k.n_weights())+
            }
            fn weight_names(&self, slot_names: &[&str]) -> Vec<String> {
                let mut names = Vec::new();
                $(names.extend(self.$k.weight_names(slot_names.get($k).copied().unwrap_or("slot")));)+
                names
            }
            fn initial_weights(&self) -> Vec<f64> {
                let mut w = Vec::new();
                $(w.extend(self.$k.initial_weights());)+
                w
            }
        }
    };
}

tuple_slots!(1; 0 A);
tuple_slots!(2; 0 A, 1 B);
tuple_slots!(3; 0 A, 1 B, 2 C);
tuple_slots!(4; 0 A, 1 B, 2 C, 3 D);
