//! Locating where a relation changes inside a step: a bracketing root
//! finder (Illinois, the modified regula falsi) on the relation's
//! difference.

use super::Compare;

/// One end of a bracket: the step fraction `θ` and the difference there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct End {
    /// Fraction of the step.
    pub theta: f64,
    /// The relation's difference `a − b` there.
    pub difference: f64,
}

/// The first `θ` of `(lo, hi]` at which the relation `op`, which holds
/// `was` at `lo` and not at `hi`, has changed, to within `tol` in `θ`.
///
/// `difference(θ)` evaluates the difference. Illinois steps (regula falsi
/// with the retained end's value halved when it is kept twice) converge
/// superlinearly on a smooth difference; after three steps in a row that
/// did not halve the bracket a bisection step is taken, so at most about
/// `4·log₂(1/tol)` evaluations are made whatever the function. Returns
/// the end on the changed side.
pub(crate) fn first_change<E>(
    op: Compare,
    was: bool,
    mut lo: End,
    mut hi: End,
    tol: f64,
    mut difference: impl FnMut(f64) -> Result<f64, E>,
) -> Result<End, E> {
    let changed = |d: f64| op.holds(d) != was;
    debug_assert!(!changed(lo.difference) && changed(hi.difference));
    // Which end the last step kept: -1 lo, +1 hi, 0 none.
    let mut kept = 0i8;
    let (mut f_lo, mut f_hi) = (lo.difference, hi.difference);
    let mut stalled = 0;
    while hi.theta - lo.theta > tol {
        let width = hi.theta - lo.theta;
        let secant = hi.theta - f_hi * width / (f_hi - f_lo);
        let theta = if secant.is_finite() && stalled < 3 {
            // Never closer to an end than half the tolerance, so that a
            // root next to an end is bracketed from both sides.
            secant.clamp(lo.theta + 0.5 * tol, hi.theta - 0.5 * tol)
        } else {
            0.5 * (lo.theta + hi.theta)
        };
        let d = difference(theta)?;
        let mid = End {
            theta,
            difference: d,
        };
        if changed(d) {
            hi = mid;
            f_hi = d;
            if kept == -1 {
                f_lo *= 0.5;
            }
            kept = -1;
        } else {
            lo = mid;
            f_lo = d;
            if kept == 1 {
                f_hi *= 0.5;
            }
            kept = 1;
        }
        stalled = if hi.theta - lo.theta > 0.5 * width {
            stalled + 1
        } else {
            0
        };
    }
    Ok(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn locate(op: Compare, f: impl Fn(f64) -> f64, tol: f64) -> (f64, usize) {
        let mut calls = 0;
        let lo = End {
            theta: 0.0,
            difference: f(0.0),
        };
        let hi = End {
            theta: 1.0,
            difference: f(1.0),
        };
        let was = op.holds(lo.difference);
        let end = first_change(op, was, lo, hi, tol, |t| {
            calls += 1;
            Ok::<f64, ()>(f(t))
        })
        .unwrap();
        (end.theta, calls)
    }

    /// A smooth crossing is found to the tolerance on the changed side,
    /// in few evaluations; a flat-then-steep one by bisection steps.
    #[test]
    fn crossings_are_bracketed_to_the_tolerance() {
        let root = 1.0 / 3.0;
        let (theta, calls) = locate(Compare::Lt, |t| (t - root) * (1.0 + t * t), 1e-13);
        assert!(theta >= root && theta - root <= 1e-13, "{theta}");
        assert!(calls <= 12, "{calls} evaluations");
        // The relation changes where the difference reaches zero from below.
        let (theta, _) = locate(Compare::Ge, |t| (t - 0.7f64).powi(3) * 1e-6 + 0.0, 1e-12);
        assert!(theta >= 0.7 && theta - 0.7 <= 1e-12);
        let steep = |t: f64| {
            if t < 0.9 {
                -1e-9
            } else {
                (t - 0.9) * 1e9 - 1e-9
            }
        };
        let (theta, calls) = locate(Compare::Gt, steep, 1e-12);
        let exact = 0.9 + 1e-18;
        assert!(theta >= exact - 1e-15 && theta - exact <= 1e-12, "{theta}");
        assert!(calls <= 250, "{calls} evaluations");
    }
}
