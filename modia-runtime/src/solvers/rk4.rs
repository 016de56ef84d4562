//! The classical 4th-order Runge–Kutta method, fixed step, with cubic
//! Hermite dense output.
//!
//! No error estimate: the step is the user's `dt` (shortened only to land on
//! a stop). The derivative at the end of each step, needed by the Hermite
//! interpolant, is also the first stage of the next step, so a step costs
//! four evaluations of the right-hand side.

use super::dense::DenseKind;
use super::method::Method;
use super::rhs::{Failure, Rhs};
use crate::{Model, Scalar, Slots};

/// Cubic Hermite interpolation on one step: the cubic through `(t, y0)` and
/// `(t + h, y1)` with slopes `f0` and `f1`, evaluated at `t + θh`.
///
/// Third-order accurate in `h` (local error `O(h⁴)`), continuous with a
/// continuous first derivative across steps.
pub fn hermite<T: Scalar>(
    theta: f64,
    h: f64,
    y0: &[T],
    y1: &[T],
    f0: &[T],
    f1: &[T],
    out: &mut [T],
) {
    let (t2, t3) = (theta * theta, theta * theta * theta);
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = (t3 - 2.0 * t2 + theta) * h;
    let h01 = 3.0 * t2 - 2.0 * t3;
    let h11 = (t3 - t2) * h;
    for i in 0..out.len() {
        out[i] = y0[i] * h00 + f0[i] * h10 + y1[i] * h01 + f1[i] * h11;
    }
}

/// RK4 with its stage buffers for one solve.
#[derive(Debug, Clone)]
pub struct Rk4<T> {
    n: usize,
    /// `k1..k4`, then `f(t + h, y_new)` as the fifth block.
    k: Vec<T>,
    ytmp: Vec<T>,
}

impl<T: Scalar> Method<T> for Rk4<T> {
    const DENSE: DenseKind = DenseKind::Hermite;

    fn with_states(n: usize) -> Self {
        Rk4 {
            n,
            k: vec![T::zero(); 5 * n],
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
        _err: Option<&mut [T]>,
    ) -> Result<(), Failure> {
        let n = self.n;
        // Stage s (1..=3) is evaluated at y + h·a_s·k_{s-1}.
        let stages = [(0.5, t + 0.5 * h), (0.5, t + 0.5 * h), (1.0, t_end)];
        for (s, &(a, ts)) in stages.iter().enumerate() {
            let (done, rest) = self.k.split_at_mut((s + 1) * n);
            let prev = &done[s * n..];
            let ha = a * h;
            for i in 0..n {
                self.ytmp[i] = y[i] + prev[i] * ha;
            }
            rhs.eval(ts, &self.ytmp, &mut rest[..n])?;
        }
        let h6 = h / 6.0;
        let h3 = h / 3.0;
        for i in 0..n {
            let k = &self.k;
            y_new[i] = y[i] + k[i] * h6 + k[n + i] * h3 + k[2 * n + i] * h3 + k[3 * n + i] * h6;
        }
        rhs.eval(t_end, y_new, &mut self.k[4 * n..])
    }

    fn reuse_last(&mut self) {
        let n = self.n;
        self.k.copy_within(4 * n.., 0);
    }

    fn interpolate(&self, theta: f64, h: f64, y0: &[T], y1: &[T], out: &mut [T]) {
        let n = self.n;
        hermite(theta, h, y0, y1, &self.k[..n], &self.k[4 * n..], out);
    }

    fn push_segment(&self, y0: &[T], y1: &[T], data: &mut Vec<T>) {
        let n = self.n;
        data.extend_from_slice(y0);
        data.extend_from_slice(y1);
        data.extend_from_slice(&self.k[..n]);
        data.extend_from_slice(&self.k[4 * n..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
    fn hermite_reproduces_cubics_exactly() {
        // y = t³ − t on [0.5, 0.75]: values and slopes at both ends.
        let (t0, h) = (0.5, 0.25);
        let y = |t: f64| t * t * t - t;
        let f = |t: f64| 3.0 * t * t - 1.0;
        let mut out = [0.0];
        for &th in &[0.0, 0.3, 0.5, 1.0] {
            hermite(
                th,
                h,
                &[y(t0)],
                &[y(t0 + h)],
                &[f(t0)],
                &[f(t0 + h)],
                &mut out,
            );
            assert!((out[0] - y(t0 + th * h)).abs() < 1e-15, "θ = {th}");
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
