//! Stored dense output: every accepted step's interpolant, so a solution can
//! be evaluated at any time of its span after the solve.
//!
//! The interpolants are plain functions of the stored data, below the
//! solvers that fill it and the trajectories that hold it: a Runge–Kutta
//! continuous extension over the stage derivatives ([`interpolate_stages`])
//! and the cubic Hermite segment ([`hermite`]).

use crate::linalg::combine;
use crate::{Scalar, SimError};

/// Which interpolant a [`DenseOutput`] holds, and so how a step is laid out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DenseKind {
    /// A Runge–Kutta continuous extension `y0 + h·Σᵢ bᵢ(θ)·kᵢ` with
    /// `bᵢ(θ) = Σₘ R[i][m]·θ^(m+1)` (the rows `R` given, one per stage):
    /// per step `[y0 | k1 … ks]`, `(1 + s)·n` entries.
    Stages(&'static [[f64; 4]]),
    /// Cubic Hermite: per step `[y0 | y1 | f0 | f1]`, `4n` entries.
    Hermite,
}

impl DenseKind {
    /// State vectors stored per step.
    pub fn blocks(self) -> usize {
        match self {
            DenseKind::Stages(r) => 1 + r.len(),
            DenseKind::Hermite => 4,
        }
    }
}

/// The weights `bᵢ(θ) = Σₘ R[i][m]·θ^(m+1)` of a continuous extension at
/// `θ ∈ [0, 1]`, into `out` (one per row of `r`).
#[inline]
pub(crate) fn stage_weights(r: &[[f64; 4]], theta: f64, out: &mut [f64]) {
    for (o, r) in out.iter_mut().zip(r) {
        *o = theta * (r[0] + theta * (r[1] + theta * (r[2] + theta * r[3])));
    }
}

/// Most stages of a continuous extension (the weights live on the stack).
pub(crate) const MAX_STAGES: usize = 8;

/// The continuous extension `y0 + h·Σᵢ bᵢ(θ)·kᵢ` at `t + θh`, from the
/// stage derivatives `k` (one block of `n = y0.len()` entries per row of `r`).
pub(crate) fn interpolate_stages<T: Scalar>(
    r: &[[f64; 4]],
    theta: f64,
    h: f64,
    y0: &[T],
    k: &[T],
    out: &mut [T],
) {
    debug_assert!(r.len() <= MAX_STAGES && k.len() == r.len() * y0.len());
    let mut w = [0.0; MAX_STAGES];
    let w = &mut w[..r.len()];
    stage_weights(r, theta, w);
    w.iter_mut().for_each(|b| *b *= h);
    combine(out, Some(y0), k, w);
}

/// Cubic Hermite interpolation on one step: the cubic through `(t, y0)` and
/// `(t + h, y1)` with slopes `f0` and `f1`, evaluated at `t + θh`.
///
/// Third-order accurate in `h` (local error `O(h⁴)`), continuous with a
/// continuous first derivative across steps.
pub(crate) fn hermite<T: Scalar>(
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

/// The piecewise interpolant of a whole solve.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseOutput<T> {
    kind: DenseKind,
    n: usize,
    /// Step boundaries: `bounds[k]..bounds[k+1]` is step `k`.
    bounds: Vec<f64>,
    /// Per-step data, `kind.blocks()·n` entries per step.
    data: Vec<T>,
    /// The state at the last boundary.
    y_end: Vec<T>,
}

impl<T: Scalar> DenseOutput<T> {
    /// An empty dense output starting at `t0` with state `y0`.
    pub fn new(kind: DenseKind, t0: f64, y0: &[T]) -> Self {
        DenseOutput {
            kind,
            n: y0.len(),
            bounds: vec![t0],
            data: Vec::new(),
            y_end: y0.to_vec(),
        }
    }

    /// The interpolant kind.
    pub fn kind(&self) -> DenseKind {
        self.kind
    }

    /// Step boundaries, from `t0` to the last time reached.
    pub fn bounds(&self) -> &[f64] {
        &self.bounds
    }

    /// Records a step ending at `t_new` with state `y_new`; `data` has
    /// already received its segment (see [`DenseOutput::data_mut`]).
    pub(crate) fn close_step(&mut self, t_new: f64, y_new: &[T]) {
        self.bounds.push(t_new);
        self.y_end.copy_from_slice(y_new);
        debug_assert_eq!(
            self.data.len(),
            (self.bounds.len() - 1) * self.kind.blocks() * self.n
        );
    }

    /// The state jumps at the last boundary (an event): the next step
    /// starts from `y`, and the interpolant there is the right value.
    pub(crate) fn jump(&mut self, y: &[T]) {
        self.y_end.copy_from_slice(y);
    }

    /// The real parts (see [`crate::Trajectory::values`]).
    pub(crate) fn values(&self) -> DenseOutput<f64> {
        let real = |v: &[T]| v.iter().map(Scalar::value).collect();
        DenseOutput {
            kind: self.kind,
            n: self.n,
            bounds: self.bounds.clone(),
            data: real(&self.data),
            y_end: real(&self.y_end),
        }
    }

    /// Where a method appends its step data.
    pub(crate) fn data_mut(&mut self) -> &mut Vec<T> {
        &mut self.data
    }

    /// Evaluates the state at time `t` into `out` (`t` within the stored span).
    ///
    /// At a step boundary the stored state is returned exactly.
    pub fn eval(&self, t: f64, out: &mut [T]) -> Result<(), SimError> {
        let (t0, t1) = (
            self.bounds[0],
            *self.bounds.last().unwrap_or(&self.bounds[0]),
        );
        if !(t >= t0 && t <= t1) {
            return Err(SimError::OutOfSpan { t, t0, t1 });
        }
        let n = self.n;
        let steps = self.bounds.len() - 1;
        // Index of the first boundary after t, so that bounds[seg] <= t.
        let seg = self.bounds.partition_point(|&b| b <= t) - 1;
        if seg >= steps {
            out.copy_from_slice(&self.y_end);
            return Ok(());
        }
        let stride = self.kind.blocks() * n;
        let d = &self.data[seg * stride..(seg + 1) * stride];
        let (a, h) = (self.bounds[seg], self.bounds[seg + 1] - self.bounds[seg]);
        let theta = (t - a) / h;
        if theta == 0.0 {
            out.copy_from_slice(&d[..n]);
            return Ok(());
        }
        match self.kind {
            DenseKind::Stages(r) => interpolate_stages(r, theta, h, &d[..n], &d[n..], out),
            DenseKind::Hermite => hermite(
                theta,
                h,
                &d[..n],
                &d[n..2 * n],
                &d[2 * n..3 * n],
                &d[3 * n..],
                out,
            ),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
