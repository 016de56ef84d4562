//! Saving during a solve: the save points (every step, or given times served
//! from the dense output of the step that contains them) and, optionally,
//! the stored dense output.

use super::method::Method;
use super::plan::Plan;
use crate::Scalar;
use crate::dense::DenseOutput;
use crate::trajectory::{Event, Stats, Trajectory};

/// Collects the result while the integrator loop runs.
pub(crate) struct Recorder<T> {
    n: usize,
    /// Given save times (sorted) and the index of the next one; `None` saves every step.
    save: Option<(Vec<f64>, usize)>,
    t: Vec<f64>,
    x: Vec<T>,
    dense: Option<DenseOutput<T>>,
    buf: Vec<T>,
    events: Vec<Event<T>>,
}

impl<T: Scalar> Recorder<T> {
    /// Starts recording at `(t0, y0)`: saves `t0` if it is a save point.
    /// `y0` is the state after the `initial` event, if there was one.
    pub fn start<Me: Method<T>>(plan: &Plan, y0: &[T], initial: Option<Event<T>>) -> Self {
        let n = y0.len();
        let mut r = Recorder {
            n,
            save: plan.save.clone().map(|ts| (ts, 0)),
            t: Vec::new(),
            x: Vec::new(),
            dense: plan.dense.then(|| DenseOutput::new(Me::DENSE, plan.t0, y0)),
            buf: vec![T::zero(); n],
            events: initial.into_iter().collect(),
        };
        match &mut r.save {
            None => {
                r.t.push(plan.t0);
                r.x.extend_from_slice(y0);
            }
            Some((ts, next)) => {
                while *next < ts.len() && ts[*next] <= plan.t0 {
                    r.t.push(ts[*next]);
                    r.x.extend_from_slice(y0);
                    *next += 1;
                }
            }
        }
        r
    }

    /// Records an accepted step from `(t, y)` to `(t_new, y_new)` of size `h`.
    ///
    /// Save times inside the step come from the method's interpolant; a save
    /// time equal to `t_new` gets `y_new` exactly.
    pub fn step<Me: Method<T>>(
        &mut self,
        method: &Me,
        t: f64,
        h: f64,
        t_new: f64,
        y: &[T],
        y_new: &[T],
    ) {
        if let Some(d) = &mut self.dense {
            method.push_segment(y, y_new, d.data_mut());
            d.close_step(t_new, y_new);
        }
        match &mut self.save {
            None => {
                self.t.push(t_new);
                self.x.extend_from_slice(y_new);
            }
            Some((ts, next)) => {
                while *next < ts.len() && ts[*next] <= t_new {
                    let ts_k = ts[*next];
                    if ts_k == t_new {
                        self.x.extend_from_slice(y_new);
                    } else {
                        method.interpolate((ts_k - t) / h, h, y, y_new, &mut self.buf);
                        self.x.extend_from_slice(&self.buf);
                    }
                    self.t.push(ts_k);
                    *next += 1;
                }
            }
        }
    }

    /// Records an event at the end of the last step: when every step is
    /// saved, its right value is saved too (at the same time, after the
    /// left one); the dense output continues from it.
    pub fn event(&mut self, event: Event<T>) {
        if let Some(d) = &mut self.dense {
            d.jump(&event.right);
        }
        if self.save.is_none() && self.t.last() == Some(&event.t) {
            self.t.push(event.t);
            self.x.extend_from_slice(&event.right);
        }
        self.events.push(event);
    }

    /// The trajectory, ending at `(t_final, y_final)`.
    pub fn finish(self, t_final: f64, y_final: &[T], stats: Stats) -> Trajectory<T> {
        Trajectory::new(
            self.n,
            self.t,
            self.x,
            t_final,
            y_final.to_vec(),
            stats,
            self.dense,
        )
        .with_events(self.events)
    }
}
