//! Solver options: a builder with documented defaults, validated up front.
//!
//! ```
//! use modia_runtime::{ErrorNorm, Options, Solver};
//! let opts = Options::default()
//!     .rtol(1e-8)
//!     .atol(1e-10)
//!     .saveat_every(0.1)
//!     .tstops(vec![2.5])
//!     .solver(Solver::Tsit5)
//!     .error_norm(ErrorNorm::WithPartials);
//! # let _ = opts;
//! ```
//!
//! Every option is checked against the span and the model when a solve
//! starts (step planning, in the solvers); a bad value is an
//! [`crate::OptionsError`] naming it, never a panic halfway
//! through a run.

use crate::error::lookup;
use crate::{Model, OptionsError, SimError};

/// Default relative tolerance.
///
/// `1e-6` keeps the values of typical engineering models to about six
/// significant digits at a modest cost with Tsit5; loosen it (the grey-box
/// training runs of the paper use `1e-3`) for speed.
pub const DEFAULT_RTOL: f64 = 1e-6;

/// Default absolute tolerance, for every state.
///
/// `1e-8`: well below `DEFAULT_RTOL` times a state of order one, so that
/// states passing through zero do not force tiny steps while small states
/// keep some accuracy. Set it per state ([`Options::atol_by_name`]) when
/// the states have very different scales. With [`ErrorNorm::WithPartials`]
/// the same absolute tolerance is applied to the state's derivative parts.
pub const DEFAULT_ATOL: f64 = 1e-8;

/// Default step budget ([`Options::max_steps`]).
pub const DEFAULT_MAX_STEPS: usize = 100_000;

/// Which integration method to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solver {
    /// Tsitouras' 5(4) pair: adaptive, FSAL, with its own free 4th-order
    /// dense output. The default.
    Tsit5,
    /// Rodas4 (Hairer & Wanner): a 6-stage, L-stable, stiffly accurate
    /// Rosenbrock method of order 4 with an embedded order-3 error
    /// estimate and a 3rd-order dense output. Each step evaluates the
    /// Jacobian `∂f/∂x` (and `∂f/∂t`) by dual numbers and LU-factorises a
    /// dense `n×n` matrix, so a step costs far more than a Tsit5 step for
    /// large `n`; but its step size is limited by accuracy only, never by
    /// stability.
    ///
    /// Which to use: **Tsit5** for non-stiff problems (the step is limited by
    /// accuracy; a Tsit5 step is cheap). **Rodas4** for stiff ones, where
    /// fast, strongly damped modes (chemical kinetics, stiff springs and
    /// dampers, small time constants, relaxation oscillations) force Tsit5
    /// to steps far below what the accuracy needs: a run of Tsit5 that takes
    /// many more steps than the solution's features suggest, or that hits
    /// `max_steps`, is the symptom. Robertson's kinetics to `t = 40` at the
    /// default tolerances take Rodas4 86 steps and Tsit5 32 645.
    ///
    /// With dual numbers, the Jacobian is taken and factorised on the real
    /// parts only; the second-derivative terms that the derivative parts
    /// need are added by differences of dual evaluations, so the
    /// sensitivities are (up to those differences) Rodas4 applied to the
    /// sensitivity system; see [`crate::solvers::rosenbrock`].
    /// `adaptive(false)` with `initial_step(h)` gives constant steps, as for Tsit5.
    Rodas4,
    /// The classical 4th-order Runge–Kutta method with a fixed step `dt`
    /// (cubic Hermite dense output). Useful as a reference and for
    /// benchmarks; no error control.
    Rk4 {
        /// The step size (the last step before a tstop or the end is shorter).
        dt: f64,
    },
}

/// What the step-size controller measures.
///
/// Why the default includes the derivative parts: a step that is accurate
/// for the values can be badly wrong for their sensitivities. On the
/// grey-box vehicle, with a norm over real parts only, Tsit5 ran at the edge
/// of its stability region for a stiff mode; the values stayed fine but the
/// forward-mode gradient was off by a factor of ~240 (DESIGN.md, step-size
/// section). One RMS norm over values and partials together is not enough
/// either: partials that are all zero (dead ReLU units) dilute it by about
/// √(1+N). So each is measured on its own and the largest one counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ErrorNorm {
    /// `max(value norm, max_j norm of derivative direction j)`, each an RMS
    /// over the states, each scaled by its own `atol + rtol·max(|y|, |ŷ|)`.
    /// For `f64` (no partials) it is the value norm.
    #[default]
    WithPartials,
    /// The RMS over the states of the real parts only (what most solvers do).
    ValuesOnly,
}

/// Absolute tolerance: one for all states, or one per state.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tolerance {
    /// The same absolute tolerance for every state.
    Scalar(f64),
    /// One absolute tolerance per state, in the order of
    /// [`crate::Model::STATES`]: what [`Options::atol_by_name`] sets, the
    /// one way to set tolerances per state (by the states' names, so that
    /// a change of the model's state order cannot shift them).
    PerState(Vec<f64>),
}

/// Where the result is saved.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SaveAt {
    /// At the start and after every accepted step (the default).
    Steps,
    /// At these times (sorted on use; duplicates dropped), from the dense
    /// output of the step that contains each, so saving does not change the
    /// steps taken.
    Times(Vec<f64>),
    /// At `t0, t0 + dt, t0 + 2·dt, …` up to `t1` (a last point within
    /// `1e-9·dt` of `t1` is put on `t1`); `t1` itself only if it is on that grid.
    Every(f64),
}

/// Options of a solve; build with [`Options::default`] and the setters,
/// the one way to set them. They are validated when a solve starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Relative tolerance (default [`DEFAULT_RTOL`]).
    pub(crate) rtol: f64,
    /// Absolute tolerance (default [`DEFAULT_ATOL`] for every state).
    pub(crate) atol: Tolerance,
    /// Save points (default: every accepted step).
    pub(crate) saveat: SaveAt,
    /// Times the solver must step onto exactly, in addition to the model's
    /// [`crate::Model::time_events`].
    pub(crate) tstops: Vec<f64>,
    /// Budget of attempted steps, accepted and rejected (default [`DEFAULT_MAX_STEPS`]).
    pub(crate) max_steps: usize,
    /// First step size; `None` guesses one (Hairer's algorithm).
    pub(crate) initial_step: Option<f64>,
    /// Largest step size; `None` for no limit but the span.
    pub(crate) max_step: Option<f64>,
    /// Integration method (default [`Solver::Tsit5`]).
    pub(crate) solver: Solver,
    /// What the step-size controller measures (default [`ErrorNorm::WithPartials`]).
    pub(crate) error_norm: ErrorNorm,
    /// Step-size control on (default). With `false`, Tsit5 and Rodas4 take constant
    /// steps of [`Options::initial_step`] (which must then be given), landing
    /// on tstops like RK4 does; meant for convergence studies.
    pub(crate) adaptive: bool,
    /// Keep the dense output of every step (default `true`), so a result can
    /// be evaluated at any time. Costs 8 state vectors per Tsit5 step; turn it
    /// off for long dual-number runs that only need the save points.
    pub(crate) dense: bool,
    /// The discrete adjoint's memory bound: `Some(k)` keeps the tapes (stages,
    /// and Rodas4's LU factors) of at most `k` steps at once, storing the
    /// state every `k` steps and recomputing each segment once in the
    /// backward sweep (one extra forward solve's work); `None` (default)
    /// keeps every step's tape. See [`crate::sensitivity::adjoint`].
    pub(crate) adjoint_stored_steps: Option<usize>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: DEFAULT_RTOL,
            atol: Tolerance::Scalar(DEFAULT_ATOL),
            saveat: SaveAt::Steps,
            tstops: Vec::new(),
            max_steps: DEFAULT_MAX_STEPS,
            initial_step: None,
            max_step: None,
            solver: Solver::Tsit5,
            error_norm: ErrorNorm::WithPartials,
            adaptive: true,
            dense: true,
            adjoint_stored_steps: None,
        }
    }
}

impl Options {
    /// Sets the relative tolerance (positive and finite).
    pub fn rtol(mut self, rtol: f64) -> Self {
        self.rtol = rtol;
        self
    }

    /// Sets one absolute tolerance for every state (positive and finite).
    pub fn atol(mut self, atol: f64) -> Self {
        self.atol = Tolerance::Scalar(atol);
        self
    }

    /// Sets the absolute tolerances of the states of model `M` named in
    /// `atol`; the other states keep the tolerance set so far (the scalar
    /// [`Options::atol`], the default, or an earlier per-state one).
    ///
    /// ```
    /// use modia_runtime::{Options, model};
    /// model! {
    ///     model Two { var x(init = 1.0), y(init = 0.0); equations { der(x) = -x; der(y) = x; } }
    /// }
    /// let opts = Options::default().atol(1e-8).atol_by_name::<Two>(&[("y", 1e-12)])?;
    /// assert_eq!(
    ///     Options::default().atol_by_name::<Two>(&[("z", 1e-9)]).unwrap_err().to_string(),
    ///     "unknown state `z`; valid state names: x, y"
    /// );
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    ///
    /// Fails for a name that is not a state of `M` (listing the states),
    /// or when an earlier per-state tolerance has another length.
    pub fn atol_by_name<M: Model>(mut self, atol: &[(&str, f64)]) -> Result<Self, SimError> {
        let states = M::STATES;
        let mut per_state = match self.atol {
            Tolerance::Scalar(a) => vec![a; states.len()],
            Tolerance::PerState(v) if v.len() == states.len() => v,
            Tolerance::PerState(v) => {
                return Err(OptionsError::AtolLength {
                    given: v.len(),
                    states,
                }
                .into());
            }
        };
        for &(name, a) in atol {
            per_state[lookup("state", states, name)?] = a;
        }
        self.atol = Tolerance::PerState(per_state);
        Ok(self)
    }

    /// Saves at the given times (within the span), served from dense output.
    pub fn saveat(mut self, times: Vec<f64>) -> Self {
        self.saveat = SaveAt::Times(times);
        self
    }

    /// Saves on the grid `t0 + k·dt` within the span.
    pub fn saveat_every(mut self, dt: f64) -> Self {
        self.saveat = SaveAt::Every(dt);
        self
    }

    /// Saves at the start and after every accepted step (the default).
    pub fn save_steps(mut self) -> Self {
        self.saveat = SaveAt::Steps;
        self
    }

    /// Times the solver must land on exactly, e.g. kinks of an input signal.
    /// It never steps across one; those outside the span are ignored.
    pub fn tstops(mut self, times: Vec<f64>) -> Self {
        self.tstops = times;
        self
    }

    /// Sets the budget of attempted steps.
    pub fn max_steps(mut self, n: usize) -> Self {
        self.max_steps = n;
        self
    }

    /// Sets the first step size (positive and finite).
    pub fn initial_step(mut self, h: f64) -> Self {
        self.initial_step = Some(h);
        self
    }

    /// Sets the largest step size (positive and finite).
    pub fn max_step(mut self, h: f64) -> Self {
        self.max_step = Some(h);
        self
    }

    /// Chooses the integration method.
    pub fn solver(mut self, solver: Solver) -> Self {
        self.solver = solver;
        self
    }

    /// Chooses what the step-size controller measures.
    pub fn error_norm(mut self, norm: ErrorNorm) -> Self {
        self.error_norm = norm;
        self
    }

    /// Switches step-size control on or off (see [`Options::adaptive`](field@Options::adaptive)).
    pub fn adaptive(mut self, adaptive: bool) -> Self {
        self.adaptive = adaptive;
        self
    }

    /// Bounds the steps whose tapes the adjoint keeps at once
    /// ([`Options::adjoint_stored_steps`](field@Options::adjoint_stored_steps)).
    pub fn adjoint_stored_steps(mut self, steps: usize) -> Self {
        self.adjoint_stored_steps = Some(steps);
        self
    }

    /// Keeps (or drops) the dense output of every step.
    pub fn dense(mut self, dense: bool) -> Self {
        self.dense = dense;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerances_by_name_resolve_against_the_states() {
        use crate::test_models::Oscillator;
        let o = Options::default().atol(1e-7);
        let named = o
            .clone()
            .atol_by_name::<Oscillator>(&[("v", 1e-3)])
            .unwrap();
        assert_eq!(named.atol, Tolerance::PerState(vec![1e-7, 1e-3]));
        let again = named.atol_by_name::<Oscillator>(&[("x", 2e-3)]).unwrap();
        assert_eq!(again.atol, Tolerance::PerState(vec![2e-3, 1e-3]));
        let e = o
            .clone()
            .atol_by_name::<Oscillator>(&[("E", 1e-3)])
            .unwrap_err();
        assert_eq!(e.to_string(), "unknown state `E`; valid state names: x, v");
        // Tolerances of another model's states are not reinterpreted.
        let e = o
            .atol_by_name::<crate::test_models::Linear>(&[("x", 1e-3)])
            .unwrap()
            .atol_by_name::<Oscillator>(&[("x", 1e-3)])
            .unwrap_err();
        assert_eq!(
            e,
            SimError::Options(OptionsError::AtolLength {
                given: 1,
                states: &["x", "v"]
            })
        );
        assert_eq!(
            e.to_string(),
            "invalid options: 1 absolute tolerances were given for the 2 states (x, v); set them \
             with Options::atol_by_name"
        );
    }
}
