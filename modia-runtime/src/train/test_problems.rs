//! Objectives with known minima, and a driver of [`Optimizer`]s, for the
//! optimisers' tests.

use super::{Optimizer, StepError, StepOutcome};
use std::convert::Infallible;

/// Value and gradient at a point.
pub(super) type Evaluation = (f64, Vec<f64>);

/// The Rosenbrock function `(1 − x)² + 100 (y − x²)²`, smallest (0) at
/// (1, 1) at the end of a curved, narrow valley.
pub(super) fn rosenbrock(p: &[f64]) -> Evaluation {
    let (x, y) = (p[0], p[1]);
    let value = (1.0 - x).powi(2) + 100.0 * (y - x * x).powi(2);
    let gradient = vec![
        -2.0 * (1.0 - x) - 400.0 * x * (y - x * x),
        200.0 * (y - x * x),
    ];
    (value, gradient)
}

/// Curvatures of [`quadratic`], condition number 10⁴.
pub(super) const CURVATURES: [f64; 5] = [1.0, 10.0, 100.0, 1e3, 1e4];

/// Minimum of [`quadratic`].
pub(super) const CENTRE: [f64; 5] = [1.0, -2.0, 3.0, 0.5, -1.0];

/// `Σ λₖ (xₖ − cₖ)² / 2` with the [`CURVATURES`] λ and the [`CENTRE`] c.
pub(super) fn quadratic(p: &[f64]) -> Evaluation {
    let d: Vec<f64> = p.iter().zip(CENTRE).map(|(x, c)| x - c).collect();
    let value = d.iter().zip(CURVATURES).map(|(d, l)| l * d * d / 2.0).sum();
    let gradient = d.iter().zip(CURVATURES).map(|(d, l)| l * d).collect();
    (value, gradient)
}

/// Up to `steps` steps of `optimizer` on `f` from `x`; the number taken
/// and the last progress (the last step's, or `Moved` for none).
pub(super) fn run<O: Optimizer>(
    optimizer: &mut O,
    x: &mut [f64],
    f: fn(&[f64]) -> Evaluation,
    steps: usize,
) -> (usize, StepOutcome) {
    let mut evaluate = |p: &[f64]| Ok::<_, Infallible>(f(p));
    for taken in 0..steps {
        let (value, gradient) = f(x);
        let progress = optimizer
            .step(x, value, &gradient, &mut evaluate)
            .unwrap_or_else(|e: StepError<Infallible>| panic!("step {}: {e:?}", taken + 1));
        if progress == StepOutcome::Converged {
            return (taken + 1, progress);
        }
    }
    (steps, StepOutcome::Moved)
}

/// Bits of the entries, to compare floats exactly.
pub(super) fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// Runs 7 steps of `fresh()` from `x0`, saves its state, runs 5 more; a
/// second `fresh()` restored from the saved state at the parameters of
/// step 7 must reach bitwise the same parameters in 5 steps.
pub(super) fn assert_resumes_bit_identically<O: Optimizer>(
    fresh: impl Fn() -> O,
    f: fn(&[f64]) -> Evaluation,
    x0: &[f64],
) {
    let mut first = fresh();
    let mut x_a = x0.to_vec();
    assert_eq!(run(&mut first, &mut x_a, f, 7), (7, StepOutcome::Moved));
    let saved = first.state();
    let text = serde_json::to_string(&saved).unwrap();
    let mut x_b = x_a.clone();
    assert_eq!(run(&mut first, &mut x_a, f, 5), (5, StepOutcome::Moved));
    let mut second = fresh();
    second
        .restore(&serde_json::from_str(&text).unwrap())
        .unwrap();
    run(&mut second, &mut x_b, f, 5);
    assert_eq!(bits(&x_a), bits(&x_b), "{x_a:?} vs {x_b:?}");
    assert_eq!(second.state(), first.state());
}
