//! The classical 4th-order Runge–Kutta method, fixed step, with cubic
//! Hermite dense output.
//!
//! No error estimate: the step is the user's `dt` (shortened only to land on
//! a stop). The derivative at the end of each step, needed by the Hermite
//! interpolant, is also the first stage of the next step, so a step costs
//! four evaluations of the right-hand side. Written as an FSAL tableau
//! ([`super::explicit`]) with that derivative as a fifth stage (`A`'s last
//! row is `b`), the Hermite cubic through `(y₀, f₀)` and `(y₁, f₁)` is a
//! continuous extension over the five stages: with `y₁ = y₀ + h·Σ bⱼkⱼ`,
//! `y(θ) = y₀ + h·[(θ − 2θ² + θ³)·k₁ + (3θ² − 2θ³)·Σ bⱼkⱼ + (θ³ − θ²)·k₅]`.

use super::explicit::{Explicit, HasTableau, Tableau};

/// RK4's coefficients, with `f(t + h, y₁)` as the FSAL fifth stage.
pub(crate) static RK4: Tableau = Tableau {
    c: &[0.0, 0.5, 0.5, 1.0, 1.0],
    a: &[
        &[],
        &[0.5],
        &[0.0, 0.5],
        &[0.0, 0.0, 1.0],
        &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    ],
    e: None,
    // bᵢ(θ) = (3θ² − 2θ³)·bᵢ, plus θ − 2θ² + θ³ for k₁ and θ³ − θ² for k₅.
    dense: &[
        [1.0, -1.5, 2.0 / 3.0, 0.0],
        [0.0, 1.0, -2.0 / 3.0, 0.0],
        [0.0, 1.0, -2.0 / 3.0, 0.0],
        [0.0, 0.5, -1.0 / 3.0, 0.0],
        [0.0, -1.0, 1.0, 0.0],
    ],
    embedded_order: 3,
    stiffness_bound: None,
};

/// Names [`RK4`].
#[derive(Debug, Clone)]
pub(crate) struct Rk4Tableau;

impl HasTableau for Rk4Tableau {
    const TABLEAU: &'static Tableau = &RK4;
}

/// RK4 with its stage buffers for one solve.
pub(crate) type Rk4<T> = Explicit<T, Rk4Tableau>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::stage_weights;
    use crate::solvers::explicit::tests::{check_structure, order_defects, weights};
    use crate::test_models::{Growth, Oscillator};
    use crate::{Options, SaveAt, Solver, solve};

    fn rk4(dt: f64) -> Options {
        Options::default().solver(Solver::Rk4 { dt })
    }

    #[test]
    fn converges_with_order_four() {
        let exact = 2f64.sin().exp();
        let errs: Vec<f64> = [10, 20, 40, 80]
            .iter()
            .map(|&n| {
                let tr =
                    solve(&Growth, &(), &[1.0], &[1.0], 0.0, 2.0, &rk4(2.0 / n as f64)).unwrap();
                assert_eq!(tr.stats().accepted_steps, n);
                assert_eq!(tr.stats().derivative_evaluations, 1 + 4 * n);
                (tr.final_state()[0] - exact).abs()
            })
            .collect();
        // Measured: errors 1.7e-5, 1.1e-6, 6.5e-8, 4.0e-9; orders 4.03, 4.02, 4.01.
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (3.7..=4.3).contains(&order),
                "observed order {order} from errors {errs:?}"
            );
        }
    }

    #[test]
    fn tableau_is_classical_rk4_with_hermite_dense_output() {
        check_structure(&RK4);
        for (order, d) in order_defects(&RK4, &weights(&RK4), 1.0) {
            if order <= 4 {
                assert!(d.abs() < 1e-15, "order {order} condition off by {d:e}");
            }
        }
        // The dense weights are the Hermite cubic's: on y' = f(t) with
        // f = 1, 2t, 3t² (k = f at the nodes) they integrate exactly, and
        // at every θ they equal the Hermite form of the same step.
        let mut w = [0.0; 5];
        for &th in &[0.2, 0.5, 0.9] {
            stage_weights(RK4.dense, th, &mut w);
            for (order, d) in order_defects(&RK4, &w, th) {
                if order <= 3 {
                    assert!(d.abs() < 1e-15, "θ = {th}, order {order}: {d:e}");
                }
            }
            let k: Vec<f64> = RK4.c.iter().map(|c| 3.0 * c * c).collect();
            let (y0, y1, h) = ([0.0], [1.0], 1.0);
            let mut herm = [0.0];
            crate::dense::hermite(th, h, &y0, &y1, &[k[0]], &[k[4]], &mut herm);
            let stages: f64 = w.iter().zip(&k).map(|(w, k)| w * k).sum();
            assert!((stages - herm[0]).abs() < 1e-15, "θ = {th}");
            assert!((stages - th.powi(3)).abs() < 1e-15, "θ = {th}");
        }
    }

    #[test]
    fn saveat_is_served_by_hermite_dense_output_and_tstops_are_hit() {
        let opts = rk4(0.1).saveat(vec![0.05, 0.333, 1.0]).tstops(vec![0.333]);
        let tr = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 1.0, &opts).unwrap();
        assert_eq!(tr.times(), &[0.05, 0.333, 1.0]);
        for (k, &t) in tr.times().iter().enumerate() {
            assert!((tr.saved(k)[0] - t.cos()).abs() < 1e-5, "t = {t}");
        }
        // 0.0 .. 0.3 in 3 steps, 0.3 .. 0.333 (landing), then 0.333 + k·0.1: 7 more.
        assert_eq!(tr.stats().accepted_steps, 11);
        let every = solve(
            &Oscillator,
            &(),
            &[1.0, 1.0],
            &[1.0, 0.0],
            0.0,
            1.0,
            &rk4(0.1),
        )
        .unwrap();
        assert_eq!(
            every.times().len(),
            11,
            "by default every step is saved, with t0"
        );
        assert_eq!(Options::default().saveat, SaveAt::Steps);
    }
}
