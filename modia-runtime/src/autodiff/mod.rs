//! Forward-mode building blocks shared by slots, models, solvers and
//! sensitivities: dual-number seeding ([`unit`]), vector–Jacobian products
//! by chunks of directions ([`forward_vjp`]) and the Jacobians of a model's
//! right-hand side ([`jacobian`]).
//!
//! This module sits below every layer that differentiates, so none of them
//! needs to import another for it.

pub mod jacobian;

use crate::Scalar;

/// Directions per chunk of the forward-mode products.
pub(crate) const LANES: usize = 8;

/// The dual number of the forward-mode vector–Jacobian products.
pub(crate) type Lane = num_dual::DualSVec64<LANES>;

/// `0 + ε_lane` in `LANES` directions.
pub(crate) fn unit(lane: usize) -> Lane {
    let mut e = [0.0; LANES];
    e[lane] = 1.0;
    Lane::with_partials(0.0, &e)
}

/// `(ā, b̄) += (∂y/∂(a, b))ᵀ · y_bar` for `y = eval(a, b)` (its outputs
/// starting from zero), by forward mode in chunks of eight entries of `a`
/// and `b` together.
///
/// One evaluation per chunk: the default of [`crate::Slot::vjp`] (inputs
/// and weights) and of [`crate::Model::derivatives_vjp`] (states and
/// parameters). An error of `eval` is returned as it is.
pub(crate) fn forward_vjp<E>(
    (a, b): (&[f64], &[f64]),
    y_bar: &[f64],
    (a_bar, b_bar): (&mut [f64], &mut [f64]),
    eval: impl Fn(&[Lane], &[Lane], &mut [Lane]) -> Result<(), E>,
) -> Result<(), E> {
    let na = a.len();
    // The entries of `a`, then those of `b`: direction j is entry j.
    let mut ab: Vec<Lane> = a.iter().chain(b).map(|&v| Lane::constant(v)).collect();
    let mut y = vec![Lane::constant(0.0); y_bar.len()];
    for start in (0..ab.len()).step_by(LANES) {
        let end = ab.len().min(start + LANES);
        for (lane, v) in ab[start..end].iter_mut().enumerate() {
            *v = unit(lane) + v.re;
        }
        y.iter_mut().for_each(|v| *v = Lane::constant(0.0));
        eval(&ab[..na], &ab[na..], &mut y)?;
        for j in start..end {
            let d: f64 = y
                .iter()
                .zip(y_bar)
                .map(|(v, &w)| v.partial(j - start) * w)
                .sum();
            *(if j < na {
                &mut a_bar[j]
            } else {
                &mut b_bar[j - na]
            }) += d;
            ab[j] = Lane::constant(ab[j].re);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualNum;

    /// `y_i = a_i·b_i + sin(a_{i+1})` over 13 entries of `a` and `b` (more than
    /// one chunk in each, a chunk straddling the two), against the analytic
    /// transpose, added to what the adjoints held.
    #[test]
    fn forward_vjp_is_the_transposed_jacobian_across_chunks() {
        let n = 13;
        let a: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 1.0).collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 / (i as f64 + 2.0)).collect();
        let y_bar: Vec<f64> = (0..n - 1).map(|i| (i as f64).cos()).collect();
        let (mut a_bar, mut b_bar) = (vec![0.5; n], vec![-0.25; n]);
        let eval = |a: &[Lane], b: &[Lane], y: &mut [Lane]| {
            for (i, y) in y.iter_mut().enumerate() {
                *y = a[i] * b[i] + a[i + 1].sin();
            }
            Ok::<(), ()>(())
        };
        forward_vjp((&a, &b), &y_bar, (&mut a_bar, &mut b_bar), eval).unwrap();
        for j in 0..n {
            let mut da = 0.5;
            let mut db = -0.25;
            if j < n - 1 {
                da += y_bar[j] * b[j];
                db += y_bar[j] * a[j];
            }
            if j > 0 {
                da += y_bar[j - 1] * a[j].cos();
            }
            assert!((a_bar[j] - da).abs() < 1e-14, "a_bar[{j}]");
            assert!((b_bar[j] - db).abs() < 1e-14, "b_bar[{j}]");
        }
    }

    /// An error of the evaluation is returned, not swallowed.
    #[test]
    fn an_error_of_the_evaluation_is_returned() {
        let eval = |_: &[Lane], _: &[Lane], _: &mut [Lane]| Err("refused");
        let r = forward_vjp((&[1.0], &[]), &[1.0], (&mut [0.0], &mut []), eval);
        assert_eq!(r, Err("refused"));
    }
}
