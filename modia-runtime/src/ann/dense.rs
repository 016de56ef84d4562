//! The arithmetic of one dense layer, forward and backward, written once for
//! every network type: [`super::Mlp`] (shape chosen at run time, buffers
//! sized at run time) and [`super::FixedMlp`] (shape fixed at compile time,
//! buffers that are arrays) both call these kernels.
//!
//! A layer's weights are `W` row-major (`W[out][in]`) then `b`; each kernel
//! reads them in that stored order.

use crate::Scalar;
use crate::slots::Weights;
use arrayvec::ArrayVec;
use std::ops::DerefMut;

/// The pre-activation `z_o = b_o + Σ_i W[o][i] x_i` of unit `o` of a layer
/// with `n_out` units, its weights `weights` (the layer's part of the
/// parameter vector) and its input `x`.
///
/// The sum runs from the bias over the row in stored order, so every
/// network type gives bitwise the same values.
#[inline(always)]
pub(super) fn pre_activation<T: Scalar, W: Weights<T>>(
    x: &[T],
    weights: W,
    n_out: usize,
    o: usize,
) -> T {
    let n_in = x.len();
    let bias = weights.at(n_out * n_in + o);
    weights
        .part(o * n_in..(o + 1) * n_in)
        .values()
        .zip(x)
        .fold(bias, |z, (w, &x)| z + w * x)
}

/// The backward pass of one layer: with `dz_o = g_o · s_o` (the output
/// adjoint `g` times the activation's slope `s`), adds `dz_o · x` to row `o`
/// of `weights_bar`'s `W` part and `dz_o` to its bias, and adds `Wᵀ dz`
/// (the adjoint of the layer's input) to `x_bar`.
///
/// Units with `dz_o = 0` (a dead ReLU, or no adjoint) are skipped: they
/// change nothing. Rows of `W` are read in stored order.
#[inline(always)]
pub(super) fn backward(
    x: &[f64],
    weights: &[f64],
    g: &[f64],
    slope: &[f64],
    weights_bar: &mut [f64],
    x_bar: &mut [f64],
) {
    let (n_in, n_out) = (x.len(), g.len());
    let w = &weights[..n_out * n_in];
    let (w_bar, b_bar) = weights_bar.split_at_mut(n_out * n_in);
    let rows = w.chunks_exact(n_in).zip(w_bar.chunks_exact_mut(n_in));
    for (((row, row_bar), bias_bar), (&g, &s)) in
        rows.zip(&mut b_bar[..n_out]).zip(g.iter().zip(slope))
    {
        let dz = g * s;
        if dz == 0.0 {
            continue;
        }
        *bias_bar += dz;
        for ((wb, xb), (&wi, &xi)) in row_bar
            .iter_mut()
            .zip(x_bar.iter_mut())
            .zip(row.iter().zip(x))
        {
            *wb += dz * xi;
            *xb += wi * dz;
        }
    }
}

/// The values of one layer's units, refilled layer after layer without
/// being moved: an array when the width is known at compile time, an
/// [`ArrayVec`] (sized to the layer, never to its capacity) when it is
/// chosen at run time.
pub(super) trait Units<T>: DerefMut<Target = [T]> {
    /// A buffer before its first [`Units::resize`] (an array of zeros, an
    /// empty `ArrayVec`: nothing is written that a move would copy).
    fn empty() -> Self;
    /// Makes it `n` units long (new units are zero; an array ignores it).
    fn resize(&mut self, n: usize);
}

/// Wrapper so an array can deref to a slice (arrays deref only by coercion).
pub(super) struct Fixed<T, const N: usize>(pub(super) [T; N]);

impl<T, const N: usize> std::ops::Deref for Fixed<T, N> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T, const N: usize> DerefMut for Fixed<T, N> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.0
    }
}

impl<T: Scalar, const N: usize> Units<T> for Fixed<T, N> {
    #[inline(always)]
    fn empty() -> Self {
        Fixed([T::from(0.0); N])
    }
    #[inline(always)]
    fn resize(&mut self, n: usize) {
        debug_assert_eq!(n, N, "a fixed layer has {N} units");
    }
}

impl<T: Scalar, const CAP: usize> Units<T> for ArrayVec<T, CAP> {
    #[inline(always)]
    fn empty() -> Self {
        ArrayVec::new()
    }
    #[inline(always)]
    fn resize(&mut self, n: usize) {
        self.truncate(n);
        let more = n.saturating_sub(self.len());
        self.extend(std::iter::repeat_n(T::from(0.0), more));
    }
}
