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
//! digits, by OrdinaryDiffEq.jl and diffrax), rounded to `f64`.

use super::dense::DenseKind;
use super::method::Method;
use super::rhs::{Failure, Rhs};
use crate::{Model, Scalar, Slots};

/// Number of stages.
pub const STAGES: usize = 7;

/// Nodes `cᵢ` (stage `i` is evaluated at `t + cᵢ·h`).
pub const C: [f64; STAGES] = [0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0];

/// The strictly lower triangle of the Runge–Kutta matrix, row by row
/// (`A[i][j]` for `j < i`; row 6 is the 5th-order solution, FSAL).
pub const A: [[f64; STAGES - 1]; STAGES] = [
    [0.0; 6],
    [0.161, 0.0, 0.0, 0.0, 0.0, 0.0],
    [-0.008480655492356989, 0.335480655492357, 0.0, 0.0, 0.0, 0.0],
    [
        2.8971530571054935,
        -6.359448489975075,
        4.3622954328695815,
        0.0,
        0.0,
        0.0,
    ],
    [
        5.325864828439257,
        -11.748883564062828,
        7.4955393428898365,
        -0.09249506636175525,
        0.0,
        0.0,
    ],
    [
        5.86145544294642,
        -12.92096931784711,
        8.159367898576159,
        -0.071584973281401,
        -0.028269050394068383,
        0.0,
    ],
    [
        0.09646076681806523,
        0.01,
        0.4798896504144996,
        1.379008574103742,
        -3.290069515436081,
        2.324710524099774,
    ],
];

/// Weights `bᵢ` of the 5th-order solution (the last row of [`A`], and 0 for the FSAL stage).
pub const B: [f64; STAGES] = [
    0.09646076681806523,
    0.01,
    0.4798896504144996,
    1.379008574103742,
    -3.290069515436081,
    2.324710524099774,
    0.0,
];

/// `bᵢ − b̂ᵢ`: the weights of the error estimate `y_new − ŷ` (5th minus
/// embedded 4th-order solution).
pub const E: [f64; STAGES] = [
    0.0017800110522257714,
    0.0008164344596567469,
    -0.007880878010261995,
    0.1447110071732629,
    -0.5823571654525552,
    0.45808210592918697,
    -0.015151515151515152,
];

/// Coefficients of the dense-output polynomials: `bᵢ(θ) = Σₖ R[i][k]·θ^(k+1)`.
pub const R: [[f64; 4]; STAGES] = [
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
];

/// The dense-output weights `bᵢ(θ)` for `θ ∈ [0, 1]` (`bᵢ(1) = bᵢ`).
#[inline]
pub fn dense_weights(theta: f64) -> [f64; STAGES] {
    R.map(|r| theta * (r[0] + theta * (r[1] + theta * (r[2] + theta * r[3]))))
}

/// The dense output `y0 + h·Σ bᵢ(θ)·kᵢ` at `t + θh`, from the stage
/// derivatives `k` (7 blocks of `n = y0.len()` entries) of one step.
pub fn interpolate<T: Scalar>(theta: f64, h: f64, y0: &[T], k: &[T], out: &mut [T]) {
    debug_assert_eq!(k.len(), STAGES * y0.len());
    let hb = dense_weights(theta).map(|b| b * h);
    combine(out, Some(y0), k, &hb);
}

/// `out = base + Σⱼ w[j]·kⱼ` with `kⱼ = k[j·n..(j+1)·n]`: one contiguous
/// pass per stage (vectorizes), the increments summed before adding `base`.
#[inline]
fn combine<T: Scalar>(out: &mut [T], base: Option<&[T]>, k: &[T], w: &[f64]) {
    let n = out.len();
    for (o, &kv) in out.iter_mut().zip(&k[..n]) {
        *o = kv * w[0];
    }
    for (j, &wj) in w.iter().enumerate().skip(1) {
        for (o, &kv) in out.iter_mut().zip(&k[j * n..(j + 1) * n]) {
            *o += kv * wj;
        }
    }
    if let Some(base) = base {
        for (o, &b) in out.iter_mut().zip(base) {
            *o = b + *o;
        }
    }
}

/// `h·|λ|` beyond which a step counts as limited by stability in
/// [`Method::stability_limited`]: Tsit5's stability region reaches `−3.51`
/// on the negative real axis; as Hairer's DOPRI5 (boundary 3.3, test 3.25)
/// the test sits a little inside it, since the controller keeps such steps
/// just below the boundary.
pub const STIFFNESS_BOUND: f64 = 3.25;

/// Tsit5 with its stage buffers for one solve.
#[derive(Debug, Clone)]
pub struct Tsit5<T> {
    n: usize,
    /// Stage derivatives, stage `s` at `k[s·n..(s+1)·n]`.
    k: Vec<T>,
    /// Stage argument.
    ytmp: Vec<T>,
}

impl<T: Scalar> Method<T> for Tsit5<T> {
    const DENSE: DenseKind = DenseKind::Tsit5;

    fn with_states(n: usize) -> Self {
        Tsit5 {
            n,
            k: vec![T::zero(); STAGES * n],
            ytmp: vec![T::zero(); n],
        }
    }

    fn first_derivative_mut(&mut self) -> &mut [T] {
        &mut self.k[..self.n]
    }

    fn step<M: Model, S: Slots>(
        &mut self,
        rhs: &mut Rhs<'_, M, S, T>,
        t: f64,
        h: f64,
        t_end: f64,
        y: &[T],
        y_new: &mut [T],
        err: Option<&mut [T]>,
    ) -> Result<(), Failure> {
        let n = self.n;
        for s in 1..STAGES {
            let (done, rest) = self.k.split_at_mut(s * n);
            let ha: [f64; STAGES - 1] = A[s].map(|a| a * h);
            let arg: &mut [T] = if s == STAGES - 1 {
                &mut *y_new
            } else {
                &mut self.ytmp
            };
            combine(arg, Some(y), done, &ha[..s]);
            let ts = if C[s] == 1.0 { t_end } else { t + C[s] * h };
            rhs.eval(ts, arg, &mut rest[..n])?;
        }
        if let Some(err) = err {
            combine(err, None, &self.k, &E.map(|e| e * h));
        }
        Ok(())
    }

    /// `h·‖k₇ − k₆‖ / ‖Y₇ − Y₆‖` (stages 6 and 7 are both at `t + h`)
    /// beyond [`STIFFNESS_BOUND`], on the real parts.
    fn stability_limited(&self, h: f64, y_new: &[T]) -> bool {
        let n = self.n;
        let (k6, k7) = self.k[(STAGES - 2) * n..].split_at(n);
        let squares = |a: &[T], b: &[T]| -> f64 {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x.value() - y.value()).powi(2))
                .sum()
        };
        let (dk, dy) = (squares(k7, k6), squares(y_new, &self.ytmp));
        dy > 0.0 && h * h * dk > STIFFNESS_BOUND * STIFFNESS_BOUND * dy
    }

    fn reuse_last(&mut self) {
        let n = self.n;
        self.k.copy_within((STAGES - 1) * n.., 0);
    }

    fn interpolate(&self, theta: f64, h: f64, y0: &[T], _y1: &[T], out: &mut [T]) {
        interpolate(theta, h, y0, &self.k, out);
    }

    fn push_segment(&self, y0: &[T], _y1: &[T], data: &mut Vec<T>) {
        data.extend_from_slice(y0);
        data.extend_from_slice(&self.k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{Growth, Linear, Oscillator};
    use crate::{Options, solve};

    fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }
    fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x * y).collect()
    }
    fn amul(v: &[f64]) -> Vec<f64> {
        (0..STAGES)
            .map(|i| (0..i).map(|j| A[i][j] * v[j]).sum())
            .collect()
    }

    /// `b·Φ(τ) − 1/γ(τ)` for the 17 rooted trees of order ≤ 5.
    fn order_defects(b: &[f64]) -> Vec<(usize, f64)> {
        let c = C.to_vec();
        let one = vec![1.0; STAGES];
        let c2 = mul(&c, &c);
        let c3 = mul(&c2, &c);
        let ac = amul(&c);
        let ac2 = amul(&c2);
        let aac = amul(&ac);
        vec![
            (1, dot(b, &one) - 1.0),
            (2, dot(b, &c) - 1.0 / 2.0),
            (3, dot(b, &c2) - 1.0 / 3.0),
            (3, dot(b, &ac) - 1.0 / 6.0),
            (4, dot(b, &c3) - 1.0 / 4.0),
            (4, dot(b, &mul(&c, &ac)) - 1.0 / 8.0),
            (4, dot(b, &ac2) - 1.0 / 12.0),
            (4, dot(b, &aac) - 1.0 / 24.0),
            (5, dot(b, &mul(&c3, &c)) - 1.0 / 5.0),
            (5, dot(b, &mul(&c2, &ac)) - 1.0 / 10.0),
            (5, dot(b, &mul(&c, &ac2)) - 1.0 / 15.0),
            (5, dot(b, &mul(&c, &aac)) - 1.0 / 30.0),
            (5, dot(b, &mul(&ac, &ac)) - 1.0 / 20.0),
            (5, dot(b, &amul(&c3)) - 1.0 / 20.0),
            (5, dot(b, &amul(&mul(&c, &ac))) - 1.0 / 40.0),
            (5, dot(b, &amul(&ac2)) - 1.0 / 60.0),
            (5, dot(b, &amul(&aac)) - 1.0 / 120.0),
        ]
    }

    #[test]
    fn rows_of_a_sum_to_c_and_fsal_row_is_b() {
        for i in 0..STAGES {
            let s: f64 = A[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-14, "row {i}: {s} vs {}", C[i]);
        }
        assert_eq!(&A[6][..], &B[..6]);
        assert_eq!(B[6], 0.0);
        assert!((B.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        assert!(E.iter().sum::<f64>().abs() < 1e-15, "b̂ sums to 1 too");
    }

    #[test]
    fn fifth_order_solution_satisfies_all_order_conditions() {
        for (order, d) in order_defects(&B) {
            assert!(d.abs() < 1e-13, "order {order} condition off by {d:e}");
        }
    }

    #[test]
    fn embedded_solution_is_of_order_four_exactly() {
        let bhat: Vec<f64> = B.iter().zip(E).map(|(b, e)| b - e).collect();
        let defects = order_defects(&bhat);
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
        let b1 = dense_weights(1.0);
        for i in 0..STAGES {
            assert!(
                (b1[i] - B[i]).abs() < 1e-14,
                "b_{i}(1) = {} vs {}",
                b1[i],
                B[i]
            );
        }
        let c = C.to_vec();
        let c2 = mul(&c, &c);
        let ac = amul(&c);
        for &th in &[0.1, 0.37, 0.5, 0.83] {
            let b = dense_weights(th);
            let conds = [
                (b.iter().sum::<f64>(), th),
                (dot(&b, &c), th.powi(2) / 2.0),
                (dot(&b, &c2), th.powi(3) / 3.0),
                (dot(&b, &ac), th.powi(3) / 6.0),
                (dot(&b, &mul(&c2, &c)), th.powi(4) / 4.0),
                (dot(&b, &mul(&c, &ac)), th.powi(4) / 8.0),
                (dot(&b, &amul(&c2)), th.powi(4) / 12.0),
                (dot(&b, &amul(&ac)), th.powi(4) / 24.0),
            ];
            for (k, (got, want)) in conds.iter().enumerate() {
                assert!(
                    (got - want).abs() < 1e-13,
                    "θ = {th}, condition {k}: {got} vs {want}"
                );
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
