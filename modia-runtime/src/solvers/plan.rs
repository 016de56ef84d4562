//! Step planning: the [`Options`] checked against one span and one model
//! and resolved into what the integrator loop reads ([`Plan`]).
//!
//! A bad value is an [`SimError::InvalidOptions`] naming it, before any
//! evaluation of the model.

use crate::error::num;
use crate::{ErrorNorm, Options, SaveAt, SimError, Solver, Tolerance};

impl Options {
    /// Checks the options against a span and a number of states and resolves
    /// them into what the integrator loop needs.
    ///
    /// `events` are the model's time events, added to the tstops. Stops
    /// outside `(t0, t1)` are ignored, so one list (e.g. a maneuver's
    /// breakpoints) serves every span it is simulated over.
    pub(crate) fn plan(
        &self,
        t0: f64,
        t1: f64,
        n_states: usize,
        events: &[f64],
    ) -> Result<Plan, SimError> {
        let bad = |m: String| Err(SimError::InvalidOptions(m));
        if !t0.is_finite() || !t1.is_finite() {
            return bad(format!(
                "the span [{}, {}] must be finite",
                num(t0),
                num(t1)
            ));
        }
        if t1 <= t0 {
            return bad(format!(
                "the span must have t1 > t0, got t0 = {}, t1 = {}",
                num(t0),
                num(t1)
            ));
        }
        if !(self.rtol.is_finite() && self.rtol > 0.0) {
            return bad(format!(
                "rtol must be positive and finite, got {}",
                num(self.rtol)
            ));
        }
        let atol = match &self.atol {
            Tolerance::Scalar(a) => vec![*a; n_states],
            Tolerance::PerState(v) => {
                if v.len() != n_states {
                    return bad(format!(
                        "atol_per_state has {} entries for {n_states} states",
                        v.len()
                    ));
                }
                v.clone()
            }
        };
        if let Some((i, a)) = atol
            .iter()
            .enumerate()
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return bad(format!(
                "atol must be positive and finite, got {} (state {i})",
                num(*a)
            ));
        }
        if self.max_steps == 0 {
            return bad("max_steps must be at least 1".into());
        }
        if self.adjoint_stored_steps == Some(0) {
            return bad("adjoint_stored_steps must be at least 1".into());
        }
        let positive = |name: &str, h: Option<f64>| match h {
            Some(h) if !(h.is_finite() && h > 0.0) => Err(SimError::InvalidOptions(format!(
                "{name} must be positive and finite, got {}",
                num(h)
            ))),
            _ => Ok(()),
        };
        positive("initial_step", self.initial_step)?;
        positive("max_step", self.max_step)?;
        let fixed_dt = match self.solver {
            Solver::Rk4 { dt } => {
                positive("the RK4 step dt", Some(dt))?;
                Some(dt)
            }
            Solver::Tsit5 | Solver::Rodas4 if !self.adaptive => match self.initial_step {
                Some(h) => Some(h),
                None => {
                    return bad(
                        "adaptive(false) needs initial_step(h), the constant step size".into(),
                    );
                }
            },
            Solver::Tsit5 | Solver::Rodas4 => None,
        };
        let in_span = |name: &str, t: f64| {
            if !t.is_finite() {
                Err(SimError::InvalidOptions(format!(
                    "{name} time {t} is not finite"
                )))
            } else if t < t0 || t > t1 {
                Err(SimError::InvalidOptions(format!(
                    "{name} time {} is outside the span [{}, {}]",
                    num(t),
                    num(t0),
                    num(t1)
                )))
            } else {
                Ok(())
            }
        };
        let save = match &self.saveat {
            SaveAt::Steps => None,
            SaveAt::Times(ts) => {
                for &t in ts {
                    in_span("saveat", t)?;
                }
                let mut ts = ts.clone();
                ts.sort_by(f64::total_cmp);
                ts.dedup();
                Some(ts)
            }
            SaveAt::Every(dt) => {
                positive("saveat_every", Some(*dt))?;
                let n = ((t1 - t0) / dt * (1.0 + 1e-12)).floor();
                if n > 1e8 {
                    return bad(format!(
                        "saveat_every({}) asks for {} save points",
                        num(*dt),
                        num(n)
                    ));
                }
                let mut ts: Vec<f64> = (0..=n as usize).map(|k| t0 + k as f64 * dt).collect();
                if let Some(last) = ts.last_mut().filter(|l| **l > t1 || t1 - **l <= 1e-9 * dt) {
                    *last = t1;
                }
                Some(ts)
            }
        };
        for &t in self.tstops.iter().filter(|t| !t.is_finite()) {
            in_span("tstops", t)?;
        }
        let mut stops: Vec<f64> = self
            .tstops
            .iter()
            .chain(events.iter().filter(|t| t.is_finite()))
            .copied()
            .filter(|&t| t > t0 && t < t1)
            .collect();
        stops.push(t1);
        stops.sort_by(f64::total_cmp);
        stops.dedup();
        Ok(Plan {
            t0,
            t1,
            rtol: self.rtol,
            atol,
            save,
            stops,
            max_steps: self.max_steps,
            initial_step: self.initial_step,
            max_step: self.max_step.unwrap_or(f64::INFINITY).min(t1 - t0),
            fixed_dt,
            error_norm: self.error_norm,
            dense: self.dense,
        })
    }
}

/// Options resolved against one span and one model: what the integrator
/// loop reads. Built by [`Options::plan`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Plan {
    /// Start of the span.
    pub t0: f64,
    /// End of the span.
    pub t1: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance of each state.
    pub atol: Vec<f64>,
    /// Sorted save times, or `None` to save after every step.
    pub save: Option<Vec<f64>>,
    /// Sorted, distinct stop times in `(t0, t1]`; the last is `t1`.
    pub stops: Vec<f64>,
    /// Budget of attempted steps.
    pub max_steps: usize,
    /// Given first step, if any.
    pub initial_step: Option<f64>,
    /// Largest step (at most the span).
    pub max_step: f64,
    /// `Some(dt)` for a fixed-step run (RK4, or Tsit5 with `adaptive(false)`).
    pub fixed_dt: Option<f64>,
    /// What the controller measures.
    pub error_norm: ErrorNorm,
    /// Whether to keep the dense output.
    pub dense: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::DEFAULT_ATOL;

    fn rejects(opts: Options, t0: f64, t1: f64, needle: &str) {
        match opts.plan(t0, t1, 2, &[]) {
            Err(SimError::InvalidOptions(m)) => {
                assert!(m.contains(needle), "message `{m}` lacks `{needle}`")
            }
            other => panic!("expected InvalidOptions containing `{needle}`, got {other:?}"),
        }
    }

    #[test]
    fn every_invalid_option_is_rejected_with_its_name() {
        let o = Options::default;
        rejects(o().rtol(0.0), 0.0, 1.0, "rtol");
        rejects(o().rtol(-1e-6), 0.0, 1.0, "rtol");
        rejects(o().rtol(f64::NAN), 0.0, 1.0, "rtol");
        rejects(o().atol(0.0), 0.0, 1.0, "atol");
        rejects(o().atol(f64::INFINITY), 0.0, 1.0, "atol");
        rejects(
            o().atol_per_state(vec![1e-8]),
            0.0,
            1.0,
            "1 entries for 2 states",
        );
        rejects(o().atol_per_state(vec![1e-8, -1.0]), 0.0, 1.0, "state 1");
        rejects(o(), 1.0, 1.0, "t1 > t0");
        rejects(o(), 1.0, 0.0, "t1 > t0");
        rejects(o(), 0.0, f64::INFINITY, "finite");
        rejects(
            o().saveat(vec![0.5, 1.5]),
            0.0,
            1.0,
            "saveat time 1.5 is outside",
        );
        rejects(o().saveat(vec![f64::NAN]), 0.0, 1.0, "saveat time NaN");
        rejects(o().saveat_every(0.0), 0.0, 1.0, "saveat_every");
        rejects(o().tstops(vec![f64::NAN]), 0.0, 1.0, "tstops time NaN");
        let plan = o()
            .tstops(vec![-0.1, 0.5, 3.0])
            .plan(0.0, 1.0, 1, &[])
            .unwrap();
        assert_eq!(
            plan.stops,
            vec![0.5, 1.0],
            "stops outside the span are ignored"
        );
        rejects(o().max_steps(0), 0.0, 1.0, "max_steps");
        rejects(
            o().adjoint_stored_steps(0),
            0.0,
            1.0,
            "adjoint_stored_steps",
        );
        rejects(o().initial_step(-1.0), 0.0, 1.0, "initial_step");
        rejects(o().max_step(f64::NAN), 0.0, 1.0, "max_step");
        rejects(o().solver(Solver::Rk4 { dt: 0.0 }), 0.0, 1.0, "RK4 step dt");
        rejects(o().adaptive(false), 0.0, 1.0, "initial_step");
        rejects(
            o().solver(Solver::Rodas4).adaptive(false),
            0.0,
            1.0,
            "initial_step",
        );
        let p = o()
            .solver(Solver::Rodas4)
            .adaptive(false)
            .initial_step(0.1)
            .plan(0.0, 1.0, 2, &[])
            .unwrap();
        assert_eq!(p.fixed_dt, Some(0.1));
        assert_eq!(
            o().solver(Solver::Rodas4)
                .plan(0.0, 1.0, 2, &[])
                .unwrap()
                .fixed_dt,
            None
        );
    }

    #[test]
    fn plan_merges_stops_and_builds_save_grids() {
        let p = Options::default()
            .tstops(vec![0.7, 0.2, 1.0])
            .plan(0.0, 1.0, 1, &[0.2, 0.5, 3.0, -1.0])
            .unwrap();
        assert_eq!(p.stops, vec![0.2, 0.5, 0.7, 1.0]);
        assert_eq!(p.save, None);
        assert_eq!(p.atol, vec![DEFAULT_ATOL]);
        let p = Options::default()
            .saveat_every(0.1)
            .plan(0.0, 1.0, 1, &[])
            .unwrap();
        let ts = p.save.unwrap();
        assert_eq!(ts.len(), 11);
        assert_eq!((ts[0], ts[3], ts[10]), (0.0, 0.30000000000000004, 1.0));
        let p = Options::default()
            .saveat_every(0.3)
            .plan(0.0, 1.0, 1, &[])
            .unwrap();
        assert_eq!(
            p.save.unwrap().len(),
            4,
            "0, 0.3, 0.6, 0.9: t1 is off the grid"
        );
        let p = Options::default()
            .saveat(vec![0.5, 0.0, 0.5])
            .plan(0.0, 1.0, 1, &[])
            .unwrap();
        assert_eq!(p.save.unwrap(), vec![0.0, 0.5]);
    }
}
