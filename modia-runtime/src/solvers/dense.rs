//! Stored dense output: every accepted step's interpolant, so a solution can
//! be evaluated at any time of its span after the solve.

use super::{rk4, tsit5};
use crate::{Scalar, SimError};

/// Which interpolant a [`DenseOutput`] holds, and so how a step is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseKind {
    /// Tsit5's own 4th-order interpolant: per step `[y0 | k1 … k7]`, `8n` entries.
    Tsit5,
    /// Cubic Hermite: per step `[y0 | y1 | f0 | f1]`, `4n` entries.
    Hermite,
}

impl DenseKind {
    /// State vectors stored per step.
    pub fn blocks(self) -> usize {
        match self {
            DenseKind::Tsit5 => 1 + tsit5::STAGES,
            DenseKind::Hermite => 4,
        }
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

    /// The data of step `k` (layout by [`DenseOutput::kind`]).
    pub(crate) fn step_data(&self, k: usize) -> &[T] {
        let stride = self.kind.blocks() * self.n;
        &self.data[k * stride..(k + 1) * stride]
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
            DenseKind::Tsit5 => tsit5::interpolate(theta, h, &d[..n], &d[n..], out),
            DenseKind::Hermite => hermite_segment(theta, h, d, n, out),
        }
        Ok(())
    }
}

fn hermite_segment<T: Scalar>(theta: f64, h: f64, d: &[T], n: usize, out: &mut [T]) {
    rk4::hermite(
        theta,
        h,
        &d[..n],
        &d[n..2 * n],
        &d[2 * n..3 * n],
        &d[3 * n..],
        out,
    );
}
