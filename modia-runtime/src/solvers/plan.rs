//! Step planning: the [`Options`] checked against one span and one model
//! and resolved into what the integrator loop reads ([`Plan`]).
//!
//! A bad value is an [`OptionsError`] naming it, before any
//! evaluation of the model.

use crate::error::{OptionsError, check_span};
use crate::{ErrorNorm, Options, SaveAt, Solver, Tolerance};

/// Checks that `value`, if given, is positive and finite, as `option` must be.
fn positive(option: &'static str, value: Option<f64>) -> Result<(), OptionsError> {
    match value {
        Some(value) if !(value.is_finite() && value > 0.0) => {
            Err(OptionsError::NotPositive { option, value })
        }
        _ => Ok(()),
    }
}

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
        states: &'static [&'static str],
        events: &[f64],
    ) -> Result<Plan, OptionsError> {
        check_span(t0, t1)?;
        positive("rtol", Some(self.rtol))?;
        let atol = match &self.atol {
            Tolerance::Scalar(a) => vec![*a; states.len()],
            Tolerance::PerState(v) if v.len() == states.len() => v.clone(),
            Tolerance::PerState(v) => {
                return Err(OptionsError::AtolLength {
                    given: v.len(),
                    states,
                });
            }
        };
        if let Some((&state, &value)) = states
            .iter()
            .zip(&atol)
            .find(|(_, a)| !(a.is_finite() && **a > 0.0))
        {
            return Err(OptionsError::AtolNotPositive { state, value });
        }
        if self.max_steps == 0 {
            return Err(OptionsError::Zero {
                option: "max_steps",
            });
        }
        if self.adjoint_stored_steps == Some(0) {
            return Err(OptionsError::Zero {
                option: "adjoint_stored_steps",
            });
        }
        positive("initial_step", self.initial_step)?;
        positive("max_step", self.max_step)?;
        let fixed_dt = match self.solver {
            Solver::Rk4 { dt } => {
                positive("the RK4 step dt", Some(dt))?;
                Some(dt)
            }
            Solver::Tsit5 | Solver::Rodas4 if !self.adaptive => match self.initial_step {
                Some(h) => Some(h),
                None => return Err(OptionsError::FixedStepWithoutStep),
            },
            Solver::Tsit5 | Solver::Rodas4 => None,
        };
        let in_span = |option: &'static str, t: f64| {
            if !t.is_finite() {
                Err(OptionsError::TimeNotFinite { option, t })
            } else if t < t0 || t > t1 {
                Err(OptionsError::TimeOutsideSpan { option, t, t0, t1 })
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
                    return Err(OptionsError::TooManySavePoints {
                        every: *dt,
                        points: n,
                    });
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

    const TWO: &[&str] = &["x", "v"];

    fn rejects(opts: Options, t0: f64, t1: f64, expected: OptionsError) {
        assert_eq!(opts.plan(t0, t1, TWO, &[]), Err(expected));
    }

    #[test]
    fn every_invalid_option_is_rejected_with_its_name() {
        use OptionsError::*;
        let o = Options::default;
        let not_positive = |option, value| NotPositive { option, value };
        rejects(o().rtol(0.0), 0.0, 1.0, not_positive("rtol", 0.0));
        rejects(o().rtol(-1e-6), 0.0, 1.0, not_positive("rtol", -1e-6));
        match o().rtol(f64::NAN).plan(0.0, 1.0, TWO, &[]) {
            Err(e @ NotPositive { option: "rtol", .. }) => {
                assert_eq!(e.to_string(), "rtol must be positive and finite, got NaN")
            }
            other => panic!("expected rtol NaN refused, got {other:?}"),
        }
        let atol = |state, value| AtolNotPositive { state, value };
        rejects(o().atol(0.0), 0.0, 1.0, atol("x", 0.0));
        rejects(o().atol(f64::INFINITY), 0.0, 1.0, atol("x", f64::INFINITY));
        let mut short = o();
        short.atol = Tolerance::PerState(vec![1e-8]);
        rejects(
            short.clone(),
            0.0,
            1.0,
            AtolLength {
                given: 1,
                states: TWO,
            },
        );
        assert_eq!(
            short.plan(0.0, 1.0, TWO, &[]).unwrap_err().to_string(),
            "1 absolute tolerances were given for the 2 states (x, v); set them with \
             Options::atol_by_name"
        );
        let mut negative = o();
        negative.atol = Tolerance::PerState(vec![1e-8, -1.0]);
        rejects(negative, 0.0, 1.0, atol("v", -1.0));
        rejects(o(), 1.0, 1.0, SpanNotIncreasing { t0: 1.0, t1: 1.0 });
        rejects(o(), 1.0, 0.0, SpanNotIncreasing { t0: 1.0, t1: 0.0 });
        rejects(
            o(),
            0.0,
            f64::INFINITY,
            SpanNotFinite {
                t0: 0.0,
                t1: f64::INFINITY,
            },
        );
        let outside = TimeOutsideSpan {
            option: "saveat",
            t: 1.5,
            t0: 0.0,
            t1: 1.0,
        };
        assert_eq!(
            outside.to_string(),
            "saveat time 1.5 is outside the span [0, 1]"
        );
        rejects(o().saveat(vec![0.5, 1.5]), 0.0, 1.0, outside);
        for (opts, option) in [
            (o().saveat(vec![f64::NAN]), "saveat"),
            (o().tstops(vec![f64::NAN]), "tstops"),
        ] {
            assert_eq!(
                opts.plan(0.0, 1.0, TWO, &[]).unwrap_err().to_string(),
                format!("{option} time NaN is not finite")
            );
        }
        rejects(
            o().saveat_every(0.0),
            0.0,
            1.0,
            not_positive("saveat_every", 0.0),
        );
        rejects(
            o().saveat_every(1e-9),
            0.0,
            1.0,
            TooManySavePoints {
                every: 1e-9,
                points: 1e9,
            },
        );
        let plan = o()
            .tstops(vec![-0.1, 0.5, 3.0])
            .plan(0.0, 1.0, &["x"], &[])
            .unwrap();
        assert_eq!(
            plan.stops,
            vec![0.5, 1.0],
            "stops outside the span are ignored"
        );
        rejects(
            o().max_steps(0),
            0.0,
            1.0,
            Zero {
                option: "max_steps",
            },
        );
        rejects(
            o().adjoint_stored_steps(0),
            0.0,
            1.0,
            Zero {
                option: "adjoint_stored_steps",
            },
        );
        rejects(
            o().initial_step(-1.0),
            0.0,
            1.0,
            not_positive("initial_step", -1.0),
        );
        assert!(matches!(
            o().max_step(f64::NAN).plan(0.0, 1.0, TWO, &[]),
            Err(NotPositive {
                option: "max_step",
                ..
            })
        ));
        rejects(
            o().solver(Solver::Rk4 { dt: 0.0 }),
            0.0,
            1.0,
            not_positive("the RK4 step dt", 0.0),
        );
        rejects(o().adaptive(false), 0.0, 1.0, FixedStepWithoutStep);
        rejects(
            o().solver(Solver::Rodas4).adaptive(false),
            0.0,
            1.0,
            FixedStepWithoutStep,
        );
        let p = o()
            .solver(Solver::Rodas4)
            .adaptive(false)
            .initial_step(0.1)
            .plan(0.0, 1.0, TWO, &[])
            .unwrap();
        assert_eq!(p.fixed_dt, Some(0.1));
        assert_eq!(
            o().solver(Solver::Rodas4)
                .plan(0.0, 1.0, TWO, &[])
                .unwrap()
                .fixed_dt,
            None
        );
    }

    #[test]
    fn plan_merges_stops_and_builds_save_grids() {
        let p = Options::default()
            .tstops(vec![0.7, 0.2, 1.0])
            .plan(0.0, 1.0, &["x"], &[0.2, 0.5, 3.0, -1.0])
            .unwrap();
        assert_eq!(p.stops, vec![0.2, 0.5, 0.7, 1.0]);
        assert_eq!(p.save, None);
        assert_eq!(p.atol, vec![DEFAULT_ATOL]);
        let p = Options::default()
            .saveat_every(0.1)
            .plan(0.0, 1.0, &["x"], &[])
            .unwrap();
        let ts = p.save.unwrap();
        assert_eq!(ts.len(), 11);
        assert_eq!((ts[0], ts[3], ts[10]), (0.0, 0.30000000000000004, 1.0));
        let p = Options::default()
            .saveat_every(0.3)
            .plan(0.0, 1.0, &["x"], &[])
            .unwrap();
        assert_eq!(
            p.save.unwrap().len(),
            4,
            "0, 0.3, 0.6, 0.9: t1 is off the grid"
        );
        let p = Options::default()
            .saveat(vec![0.5, 0.0, 0.5])
            .plan(0.0, 1.0, &["x"], &[])
            .unwrap();
        assert_eq!(p.save.unwrap(), vec![0.0, 0.5]);
    }
}
