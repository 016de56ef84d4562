//! Tsitouras' 5(4) Runge–Kutta pair (Ch. Tsitouras, "Runge–Kutta pairs of
//! order 5(4) satisfying only the first column simplifying assumption",
//! Computers & Mathematics with Applications 62 (2011) 770–775).
//!
//! Seven stages, FSAL (the seventh stage is `f` at the new point, reused as
//! the first stage of the next step), a 4th-order embedded solution for the
//! error estimate, and a free 4th-order dense output: `y(t + θh) = y +
//! h·Σ bᵢ(θ)·kᵢ` with polynomials `bᵢ(θ)` that need no extra evaluation. It
//! is the default explicit method of DifferentialEquations.jl and diffrax;
//! the coefficients below are those of the paper (as tabulated, to 80
//! digits, by OrdinaryDiffEq.jl and diffrax), rounded to `f64`. The step,
//! its reverse and the interpolant are those of every explicit tableau
//! ([`super::explicit`]).

use super::explicit::{Explicit, HasTableau, Tableau};

/// Tsit5's coefficients.
pub(crate) static TSIT5: Tableau = Tableau {
    c: &[0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0],
    a: &[
        &[],
        &[0.161],
        &[-0.008480655492356989, 0.335480655492357],
        &[2.8971530571054935, -6.359448489975075, 4.3622954328695815],
        &[
            5.325864828439257,
            -11.748883564062828,
            7.4955393428898365,
            -0.09249506636175525,
        ],
        &[
            5.86145544294642,
            -12.92096931784711,
            8.159367898576159,
            -0.071584973281401,
            -0.028269050394068383,
        ],
        // b, the 5th-order solution (FSAL).
        &[
            0.09646076681806523,
            0.01,
            0.4798896504144996,
            1.379008574103742,
            -3.290069515436081,
            2.324710524099774,
        ],
    ],
    e: Some(&[
        0.0017800110522257714,
        0.0008164344596567469,
        -0.007880878010261995,
        0.1447110071732629,
        -0.5823571654525552,
        0.45808210592918697,
        -0.015151515151515152,
    ]),
    dense: &[
        [
            1.0,
            -2.763706197274826,
            2.9132554618219126,
            -1.0530884977290216,
        ],
        [0.0, 0.13169999999999998, -0.2234, 0.1017],
        [
            0.0,
            3.9302962368947516,
            -5.941033872131505,
            2.490627285651253,
        ],
        [
            0.0,
            -12.411077166933676,
            30.33818863028232,
            -16.548102889244902,
        ],
        [0.0, 37.50931341651104, -88.1789048947664, 47.37952196281928],
        [
            0.0,
            -27.896526289197286,
            65.09189467479366,
            -34.87065786149661,
        ],
        [0.0, 1.5, -4.0, 2.5],
    ],
    embedded_order: 4,
    // Tsit5's stability region reaches −3.51 on the negative real axis; as
    // Hairer's DOPRI5 (boundary 3.3, test 3.25) the test sits a little
    // inside it, since the controller keeps such steps just below the
    // boundary.
    stiffness_bound: Some(3.25),
};

/// Names [`TSIT5`].
#[derive(Debug, Clone)]
pub(crate) struct Tsit5Tableau;

impl HasTableau for Tsit5Tableau {
    const TABLEAU: &'static Tableau = &TSIT5;
}

/// Tsit5 with its stage buffers for one solve.
pub(crate) type Tsit5<T> = Explicit<T, Tsit5Tableau>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::stage_weights;
    use crate::solvers::explicit::tests::{check_structure, order_defects, weights};
    use crate::test_models::{Growth, Linear, Oscillator};
    use crate::{Options, solve};

    #[test]
    fn tableau_is_fsal_and_consistent() {
        check_structure(&TSIT5);
        assert_eq!(TSIT5.stages(), 7);
    }

    #[test]
    fn fifth_order_solution_satisfies_all_order_conditions() {
        for (order, d) in order_defects(&TSIT5, &weights(&TSIT5), 1.0) {
            assert!(d.abs() < 1e-13, "order {order} condition off by {d:e}");
        }
    }

    #[test]
    fn embedded_solution_is_of_order_four_exactly() {
        let e = TSIT5.e.unwrap();
        let bhat: Vec<f64> = weights(&TSIT5).iter().zip(e).map(|(b, e)| b - e).collect();
        let defects = order_defects(&TSIT5, &bhat, 1.0);
        for &(order, d) in &defects {
            if order <= 4 {
                assert!(d.abs() < 1e-13, "order {order} condition off by {d:e}");
            }
        }
        let worst5 = defects
            .iter()
            .filter(|(o, _)| *o == 5)
            .map(|(_, d)| d.abs())
            .fold(0.0, f64::max);
        assert!(
            worst5 > 1e-4,
            "the embedded method must not be of order 5 ({worst5:e})"
        );
    }

    #[test]
    fn dense_weights_are_a_fourth_order_continuous_extension() {
        let mut b = [0.0; 7];
        for &th in &[0.1, 0.37, 0.5, 0.83] {
            stage_weights(TSIT5.dense, th, &mut b);
            for (order, d) in order_defects(&TSIT5, &b, th) {
                if order <= 4 {
                    assert!(d.abs() < 1e-13, "θ = {th}, order {order}: {d:e}");
                }
            }
        }
    }

    /// Relative global error at t = 5 of x' = 3·x·cos t, x(0) = 1
    /// (x = exp(3 sin t)) with `n` constant steps.
    fn fixed_step_error(n: usize) -> f64 {
        let h = 5.0 / n as f64;
        let opts = Options::default().adaptive(false).initial_step(h);
        let tr = solve(&Growth, &(), &[3.0], &[1.0], 0.0, 5.0, &opts).unwrap();
        assert_eq!(tr.stats().accepted_steps, n);
        assert_eq!(
            tr.stats().derivative_evaluations,
            1 + 6 * n,
            "FSAL: six new evaluations per step"
        );
        let exact = (3.0 * 5f64.sin()).exp();
        (tr.final_state()[0] - exact).abs() / exact
    }

    #[test]
    fn converges_with_order_five() {
        // Measured: errors 6.1e-5, 1.6e-6, 4.8e-8, 1.4e-9; orders 5.21, 5.11, 5.04.
        let errs: Vec<f64> = [20, 40, 80, 160]
            .iter()
            .map(|&n| fixed_step_error(n))
            .collect();
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (4.7..=5.3).contains(&order),
                "observed order {order} from errors {errs:?}"
            );
        }
    }

    #[test]
    fn adaptive_solution_of_a_linear_problem_meets_a_tight_tolerance() {
        let opts = Options::default().rtol(1e-10).atol(1e-12);
        let tr = solve(&Linear, &(), &[-1.0], &[0.0], 0.0, 1.0, &opts).unwrap();
        let exact = 1.0 - (-1.0f64).exp();
        let e = (tr.final_state()[0] - exact).abs();
        assert!(e < 1e-8, "error {e:e}");
        assert_eq!(tr.final_time(), 1.0);
        let s = tr.stats();
        assert!(s.accepted_steps > 5 && s.accepted_steps < 200, "{s:?}");
    }

    #[test]
    fn dense_output_between_steps_is_as_accurate_as_the_steps() {
        let opts = Options::default().rtol(1e-9).atol(1e-9);
        let tr = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 10.0, &opts).unwrap();
        let end_err = (tr.final_state()[0] - 10f64.cos()).abs();
        let mut rng = crate::test_models::Lcg(7);
        let mut worst: f64 = 0.0;
        let mut x = [0.0; 2];
        for _ in 0..100 {
            let t = 10.0 * rng.next_f64();
            tr.interpolate(t, &mut x).unwrap();
            worst = worst
                .max((x[0] - t.cos()).abs())
                .max((x[1] + t.sin()).abs());
        }
        assert!(
            worst < 1e-7,
            "dense output error {worst:e} (step-end error {end_err:e})"
        );
        assert!(
            worst < 20.0 * end_err.max(1e-9),
            "dense {worst:e} vs step end {end_err:e}"
        );
    }
}
