//! Comparing the events of two solutions of one system, built two ways.

use modia_runtime::Solution;

/// Asserts that `a` and `b` have at least `min` events after the start and
/// the same number, each pair within `tol` in time. Events at the start are
/// left out: whether a relation switches there depends on how each model
/// states it (a hand-derived relation takes its value at the start, a curve
/// parameter may start on its side already).
pub fn assert_same_event_times(a: &Solution, b: &Solution, min: usize, tol: f64) {
    let after_start = |s: &Solution| -> Vec<f64> {
        s.events()
            .iter()
            .map(|e| e.t)
            .filter(|&t| t > 0.0)
            .collect()
    };
    let (ta, tb) = (after_start(a), after_start(b));
    assert!(
        ta.len() >= min,
        "{} events, at least {min} expected: {ta:?}",
        ta.len()
    );
    assert_eq!(ta.len(), tb.len(), "{ta:?} vs {tb:?}");
    for (x, y) in ta.iter().zip(&tb) {
        assert!((x - y).abs() < tol, "{ta:?} vs {tb:?}");
    }
}
