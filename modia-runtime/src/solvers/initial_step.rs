//! Automatic first step size (Hairer, Nørsett & Wanner I, II.4, "starting
//! step size"): one extra evaluation of the right-hand side.
//!
//! With `d0 = ‖y0‖`, `d1 = ‖f(t0, y0)‖` and, after an explicit Euler step of
//! `h0 = 0.01·d0/d1`, `d2 = ‖f1 − f0‖ / h0` (an estimate of the second
//! derivative), the step is `min(100·h0, (0.01 / max(d1, d2))^(1/(p+1)))`.
//! The norms are the solver's own error norm (so, by default, partials count).

use super::norm::error_norm;
use super::plan::Plan;
use super::rhs::Rhs;
use crate::{Model, Scalar, Slots};

/// The first step for a method of order `order` from `(t0, y0)` with
/// `f0 = f(t0, y0)`, at most `limit`.
///
/// If the trial evaluation fails (NaN, a model error), the cautious `h0` is
/// returned and the step controller takes it from there.
pub fn initial_step<M: Model, S: Slots, T: Scalar>(
    rhs: &mut Rhs<'_, M, S, T>,
    t0: f64,
    y0: &[T],
    f0: &[T],
    plan: &Plan,
    order: u32,
    limit: f64,
) -> f64 {
    let norm = |v: &[T]| error_norm(v, y0, y0, &plan.atol, plan.rtol, plan.error_norm);
    let d0 = norm(y0);
    let d1 = norm(f0);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(limit);
    let y1: Vec<T> = y0.iter().zip(f0).map(|(&y, &f)| y + f * h0).collect();
    let mut f1 = vec![T::zero(); y0.len()];
    if rhs.eval(t0 + h0, &y1, &mut f1).is_err() {
        return h0;
    }
    for (a, &b) in f1.iter_mut().zip(f0) {
        *a -= b;
    }
    let d2 = norm(&f1) / h0;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dm).powf(1.0 / f64::from(order + 1))
    };
    let h = (100.0 * h0).min(h1).min(limit);
    if h.is_finite() && h > 0.0 { h } else { h0 }
}
