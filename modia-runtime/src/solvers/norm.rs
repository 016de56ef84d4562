//! The error norm that the step-size controller compares with 1.
//!
//! For the real parts, with `sc_i = atol_i + rtol·max(|y_i|, |ŷ_i|)`, the
//! value norm is `RMS_i(err_i / sc_i)`. For each derivative direction `j` of
//! a dual number, the partials get their own scale and their own RMS:
//! `norm_j = RMS_i(err_ij / (atol_i + rtol·max(|y_ij|, |ŷ_ij|)))`. The norm
//! with partials is the largest of them all, so a direction whose partials
//! are all zero (a dead ReLU unit) cannot dilute the others, and a
//! sensitivity that needs small steps gets them even when the values would
//! not. See [`ErrorNorm`] for the measurements behind this choice.

use crate::{ErrorNorm, Scalar};

/// Scaled RMS norm of a local error estimate.
///
/// `err` is the error estimate of a step from `y0` to `y1`; all three have
/// one entry per state, as does `atol`. With [`ErrorNorm::WithPartials`] the
/// result is `max(value norm, max_j norm_j)`; with
/// [`ErrorNorm::ValuesOnly`] it is the value norm. An empty state vector has
/// norm 0. A NaN anywhere makes the result NaN (the controller rejects it).
pub fn error_norm<T: Scalar>(
    err: &[T],
    y0: &[T],
    y1: &[T],
    atol: &[f64],
    rtol: f64,
    kind: ErrorNorm,
) -> f64 {
    let n = err.len();
    debug_assert!(y0.len() == n && y1.len() == n && atol.len() == n);
    if n == 0 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..n {
        let sc = atol[i] + rtol * y0[i].value().abs().max(y1[i].value().abs());
        let r = err[i].value() / sc;
        sum += r * r;
    }
    let mut norm = (sum / n as f64).sqrt();
    if kind == ErrorNorm::WithPartials {
        for j in 0..T::PARTIALS {
            let nj = partial_norm(err, y0, y1, atol, rtol, j);
            // `max` would drop a NaN; keep it so that the step is rejected.
            if nj.is_nan() || nj > norm {
                norm = nj;
            }
        }
    }
    norm
}

/// `norm_j`, the scaled RMS of derivative direction `j` of the error.
fn partial_norm<T: Scalar>(
    err: &[T],
    y0: &[T],
    y1: &[T],
    atol: &[f64],
    rtol: f64,
    j: usize,
) -> f64 {
    let n = err.len();
    let mut sum = 0.0;
    for i in 0..n {
        let sc = atol[i] + rtol * y0[i].partial(j).abs().max(y1[i].partial(j).abs());
        let r = err[i].partial(j) / sc;
        sum += r * r;
    }
    (sum / n as f64).sqrt()
}

/// The derivative direction whose norm made [`error_norm`] (with
/// [`ErrorNorm::WithPartials`]) exceed the value norm, the largest such one
/// (a NaN counts as largest), or `None` when the values dominate: what a
/// step-size underflow reports.
pub(crate) fn dominant_partial<T: Scalar>(
    err: &[T],
    y0: &[T],
    y1: &[T],
    atol: &[f64],
    rtol: f64,
) -> Option<usize> {
    let values = error_norm(err, y0, y1, atol, rtol, ErrorNorm::ValuesOnly);
    let mut best: Option<(usize, f64)> = None;
    for j in 0..T::PARTIALS {
        let nj = partial_norm(err, y0, y1, atol, rtol, j);
        let nj = if nj.is_nan() { f64::INFINITY } else { nj };
        if nj > values && best.is_none_or(|(_, b)| nj > b) {
            best = Some((j, nj));
        }
    }
    best.map(|(j, _)| j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualSVec64;

    type D3 = DualSVec64<3>;

    #[test]
    fn value_norm_is_the_scaled_rms() {
        let err = [1e-6, -2e-6];
        let y0 = [1.0, -3.0];
        let y1 = [2.0, -1.0];
        let atol = [1e-6, 1e-6];
        // sc = 1e-6 + 1e-3 * [2, 3]
        let want = (((1e-6f64 / 2.001e-3).powi(2) + (2e-6f64 / 3.001e-3).powi(2)) / 2.0).sqrt();
        let got = error_norm(&err, &y0, &y1, &atol, 1e-3, ErrorNorm::WithPartials);
        assert!((got - want).abs() < 1e-15 * want, "{got} vs {want}");
    }

    #[test]
    fn partials_count_on_their_own_without_dilution() {
        // Values exact; direction 0 carries an error, directions 1 and 2 are
        // all zero (they must not dilute direction 0).
        let err = [
            D3::with_partials(0.0, &[1e-4, 0.0, 0.0]),
            D3::with_partials(0.0, &[0.0, 0.0, 0.0]),
        ];
        let y = [
            D3::with_partials(1.0, &[1.0, 0.0, 0.0]),
            D3::with_partials(1.0, &[0.0, 0.0, 0.0]),
        ];
        let atol = [1e-6, 1e-6];
        let with = error_norm(&err, &y, &y, &atol, 1e-3, ErrorNorm::WithPartials);
        // direction 0: RMS of [1e-4 / (1e-6 + 1e-3), 0]
        let want = (1e-4 / 1.001e-3) / 2f64.sqrt();
        assert!((with - want).abs() < 1e-14, "{with} vs {want}");
        let values = error_norm(&err, &y, &y, &atol, 1e-3, ErrorNorm::ValuesOnly);
        assert_eq!(values, 0.0);
        // A diluted norm (one RMS over values and partials) would be
        // sqrt(1 + 3) = 2 times smaller; this one is not.
        assert!(with > 0.07);
    }

    #[test]
    fn the_dominant_partial_is_the_largest_beyond_the_values() {
        let y = [D3::with_partials(1.0, &[1.0, 1.0, 1.0])];
        let err = [D3::with_partials(1e-9, &[1e-3, 1e-2, 0.0])];
        assert_eq!(dominant_partial(&err, &y, &y, &[1e-6], 1e-3), Some(1));
        let values = [D3::with_partials(1.0, &[1e-9, 0.0, 0.0])];
        assert_eq!(dominant_partial(&values, &y, &y, &[1e-6], 1e-3), None);
        assert_eq!(
            dominant_partial(&[1.0], &[1.0], &[1.0], &[1e-6], 1e-3),
            None
        );
    }

    #[test]
    fn nan_propagates_and_empty_is_zero() {
        let e = [D3::with_partials(0.0, &[f64::NAN])];
        let y = [D3::constant(1.0)];
        assert!(error_norm(&e, &y, &y, &[1.0], 1.0, ErrorNorm::WithPartials).is_nan());
        assert_eq!(
            error_norm::<f64>(&[], &[], &[], &[], 1.0, ErrorNorm::WithPartials),
            0.0
        );
    }
}
