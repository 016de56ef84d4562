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
use crate::autodiff::{Lane, forward_vjp};
use std::convert::Infallible;
use std::ops::Range;

/// One replaceable part: a function from the slot's inputs (and its
/// weights) to its outputs.
pub trait Slot {
    /// Number of inputs this implementation takes.
    fn n_inputs(&self) -> usize;
    /// Number of outputs it produces.
    fn n_outputs(&self) -> usize;
    /// Number of weights (its part of the flat parameter vector).
    fn n_weights(&self) -> usize;
    /// How many of the weights, at their start, are set rather than
    /// trained (a [`crate::ann::Prescaled`] input map): named entries of
    /// the parameter vector that [`crate::Simulation::slot_weights`]
    /// leaves out. None by default.
    fn fixed_weights(&self) -> usize {
        0
    }
    /// Whether the model must evaluate the original equations first; their
    /// results are in `outputs` when [`Slot::eval`] is called.
    fn needs_physics(&self) -> bool;
    /// Computes the outputs. On entry `outputs` holds the physics' values if
    /// [`Slot::needs_physics`], zeros otherwise. `weights` is this slot's
    /// part of the parameter vector, read with [`Weights::at`] or
    /// [`Weights::values`].
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]);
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
    /// Rewrites `weights` so that the slot computes the same function of
    /// `x` when its inputs reach it as `(x − to.0)·to.1` instead of
    /// `(x − from.0)·from.1` (offsets and scales per input), as a network
    /// does by absorbing the change into its first layer; `false` if the
    /// slot cannot (the default), leaving `weights` as they were.
    fn absorb_input_map(
        &self,
        weights: &mut [f64],
        from: (&[f64], &[f64]),
        to: (&[f64], &[f64]),
    ) -> bool {
        let _ = (weights, from, to);
        false
    }
    /// Replaces the slot's own input map (the entries it sets rather than
    /// trains, [`Slot::fixed_weights`]) by `offset` and `scale`, keeping the
    /// function of its inputs ([`Slot::absorb_input_map`]); `false` if it
    /// has no input map or cannot keep the function (the default).
    fn remap_inputs(&self, weights: &mut [f64], offset: &[f64], scale: &[f64]) -> bool {
        let _ = (weights, offset, scale);
        false
    }
    /// Adds the vector–Jacobian products of the slot's contribution at
    /// `inputs`: `(∂y/∂inputs)ᵀ · outputs_bar` to `inputs_bar` and
    /// `(∂y/∂weights)ᵀ · outputs_bar` to `weights_bar`, where `y` is what
    /// [`Slot::eval`] computes (for a slot that [`Slot::needs_physics`],
    /// what it adds to the physics, as [`crate::ann::Residual`] does: the
    /// adjoint gradient assumes that form). The adjoint gradient
    /// ([`crate::sensitivity::adjoint`]) pulls the slot's output adjoints
    /// back through it.
    ///
    /// The default runs [`Slot::eval`] in forward mode, eight inputs or
    /// weights per evaluation; a network overrides it with backpropagation.
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        let eval = |x: &[Lane], w: &[Lane], y: &mut [Lane]| {
            self.eval(x, w, y);
            Ok::<(), Infallible>(())
        };
        let Ok(()) = forward_vjp(
            (inputs, weights),
            outputs_bar,
            (inputs_bar, weights_bar),
            eval,
        );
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
    fn eval<T: Scalar, W: Weights<T>>(
        &self,
        slot: usize,
        inputs: &[T],
        weights: W,
        outputs: &mut [T],
    );
    /// Total number of weights of all slots.
    fn weight_count(&self) -> usize;
    /// Names of all weights, given the slot names of the model.
    fn weight_names(&self, slot_names: &[&str]) -> Vec<String>;
    /// All initial weights, concatenated.
    fn initial_weights(&self) -> Vec<f64>;
    /// [`Slot::remap_inputs`] of slot `slot`, on the weights of every slot
    /// (`weights`, slot after slot); `false` by default.
    fn remap_inputs(
        &self,
        slot: usize,
        weights: &mut [f64],
        offset: &[f64],
        scale: &[f64],
    ) -> bool {
        let _ = (slot, weights, offset, scale);
        false
    }
    /// Adds slot `slot`'s vector–Jacobian products at `inputs` to
    /// `inputs_bar` and `weights_bar` (see [`Slot::vjp`]); `weights` and
    /// `weights_bar` are the whole weight tail, as in [`Slots::eval`]. The
    /// default runs [`Slots::eval`] in forward mode over the whole tail.
    fn vjp(
        &self,
        slot: usize,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        let eval = |x: &[Lane], w: &[Lane], y: &mut [Lane]| {
            self.eval(slot, x, w, y);
            Ok::<(), Infallible>(())
        };
        let Ok(()) = forward_vjp(
            (inputs, weights),
            outputs_bar,
            (inputs_bar, weights_bar),
            eval,
        );
    }
}

/// How a slot reads its weights, in the scalar type `T` of the evaluation.
///
/// Normally the weights are a slice of the parameter vector in that same
/// type (`&[T]`), and their derivative parts flow into the outputs. Inside
/// an algebraic loop, the Newton iteration evaluates the loop in its own
/// dual type to get the Jacobian with respect to the tearing variables;
/// there the weights enter by value only ([`Constant`]).
pub trait Weights<T: Scalar>: Copy {
    /// The view of a sub-range (a slice for slices, vectors and arrays).
    type Part: Weights<T>;
    /// Number of weights in view.
    fn count(&self) -> usize;
    /// Weight `i` (panics when `i >= count()`, as slice indexing does).
    fn at(&self, i: usize) -> T;
    /// The weights in `range`.
    fn part(self, range: Range<usize>) -> Self::Part;
    /// The weights in order.
    fn values(self) -> impl Iterator<Item = T>;
}

/// Weights held in the evaluation's own scalar type, as a slice.
macro_rules! slice_weights {
    ($($ty:ty => [$($generics:tt)*]),*) => {$(
        impl<$($generics)*> Weights<T> for $ty {
            type Part = &'a [T];
            #[inline]
            fn count(&self) -> usize {
                <[T]>::len(&self[..])
            }
            #[inline]
            fn at(&self, i: usize) -> T {
                self[i]
            }
            #[inline]
            fn part(self, range: Range<usize>) -> &'a [T] {
                &self[range]
            }
            #[inline]
            fn values(self) -> impl Iterator<Item = T> {
                <[T]>::iter(&self[..]).copied()
            }
        }
    )*};
}

slice_weights!(
    &'a [T] => ['a, T: Scalar],
    &'a Vec<T> => ['a, T: Scalar],
    &'a [T; N] => ['a, T: Scalar, const N: usize]
);

/// Weights of any scalar type seen by their values only: constants of the
/// evaluation's type, with zero derivative parts.
#[derive(Debug, Clone, Copy)]
pub struct Constant<'a, W>(pub &'a [W]);

impl<'a, T: Scalar, W: Scalar> Weights<T> for Constant<'a, W> {
    type Part = Constant<'a, W>;
    #[inline]
    fn count(&self) -> usize {
        self.0.len()
    }
    #[inline]
    fn at(&self, i: usize) -> T {
        T::constant(self.0[i].value())
    }
    #[inline]
    fn part(self, range: Range<usize>) -> Self {
        Constant(&self.0[range])
    }
    #[inline]
    fn values(self) -> impl Iterator<Item = T> {
        self.0.iter().map(|w| T::constant(w.value()))
    }
}

/// Input, output and weight counts of one slot implementation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SlotShape {
    /// Inputs taken.
    pub inputs: usize,
    /// Outputs produced.
    pub outputs: usize,
    /// Weights (its part of the flat parameter vector).
    pub weights: usize,
    /// How many of them, at their start, are set rather than trained
    /// ([`Slot::fixed_weights`]).
    pub fixed: usize,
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
    fn eval<T: Scalar, W: Weights<T>>(
        &self,
        _slot: usize,
        _inputs: &[T],
        _weights: W,
        _outputs: &mut [T],
    ) {
    }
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
        fixed: a.fixed_weights(),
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
            fn eval<T: Scalar, W: Weights<T>>(&self, slot: usize, inputs: &[T], weights: W, outputs: &mut [T]) {
                let mut start = 0;
                $(
                    let n = self.$k.n_weights();
                    if slot == $k {
                        return self.$k.eval(inputs, weights.part(start..start + n), outputs);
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
            fn remap_inputs(&self, slot: usize, weights: &mut [f64], offset: &[f64], scale: &[f64]) -> bool {
                let mut start = 0;
                $(
                    let n = self.$k.n_weights();
                    if slot == $k {
                        return self.$k.remap_inputs(&mut weights[start..start + n], offset, scale);
                    }
                    start += n;
                )+
                let _ = start;
                false
            }
            fn vjp(&self, slot: usize, inputs: &[f64], weights: &[f64], outputs_bar: &[f64], inputs_bar: &mut [f64], weights_bar: &mut [f64]) {
                let mut start = 0;
                $(
                    let n = self.$k.n_weights();
                    if slot == $k {
                        let range = start..start + n;
                        return self.$k.vjp(inputs, &weights[range.clone()], outputs_bar, inputs_bar, &mut weights_bar[range]);
                    }
                    start += n;
                )+
                let _ = start;
            }
        }
    };
}

tuple_slots!(1; 0 A);
tuple_slots!(2; 0 A, 1 B);
tuple_slots!(3; 0 A, 1 B, 2 C);
tuple_slots!(4; 0 A, 1 B, 2 C, 3 D);
