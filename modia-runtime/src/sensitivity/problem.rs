//! One entry point for sensitivities: a [`SensitivityProblem`] is a
//! [`Simulation`](crate::Simulation) over a span with its options, and
//! everything it holds (parameters and initial values set by name, slots
//! and their weights) carries over to its gradients, trajectory
//! sensitivities and Jacobians.
//!
//! ```
//! use modia_runtime::{CheckpointMse, Method, Options, Simulation, Wrt, model};
//!
//! model! {
//!     model Drag {
//!         param mass = 1.0, c = 0.5;
//!         var v(init = 10.0);
//!         equations { mass * der(v) = -c * v; }
//!     }
//! }
//!
//! let mut sim = Simulation::new(Drag);
//! sim.set("c", 0.4)?.set_init("v", 8.0)?;
//! let prob = sim.problem(0.0, 2.0, &Options::default())?;
//! let loss = CheckpointMse::new(&["v"], vec![1.0, 2.0], vec![vec![6.0], vec![3.0]])?;
//! let wrt = Wrt::params(&["mass", "c"]).and(Wrt::init(&["v"]));
//! let g = prob.gradient(&loss, &wrt, Method::Auto)?;
//! assert_eq!(g.method, Method::Forward { width: 8 }); // three directions: one pass
//! assert!(g.value > 0.0 && g.gradient[2] > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::adjoint::adjoint_gradient;
use super::forward::{
    WIDTHS, chunk_width, gradient_of_width, pass_rounds, trajectory_sensitivities,
};
use super::gradient::{Gradient, GradientError, TrajectorySensitivities, prepare};
use super::jacobian::{parameter_jacobian, state_jacobian};
use super::loss::{Loss, LossContext};
use super::wrt::{Direction, Wrt, describe};
use crate::error::num;
use crate::{ErrorNorm, Model, Options, SimError, Slots, Solver};
use nalgebra::DMatrix;

/// How a gradient is computed.
///
/// # The cost model of `Auto`
///
/// Costs are in `f64` solves of the problem (the primal). A right-hand side
/// in dual numbers of `N` lanes costs about `(15 + N) / 10` of an `f64`
/// one (the `grey_box` bench of `gbm-vehicle`: a pass costs `a + b·N` with
/// `a ≈ 15 b`; `Dual64` measured 1.5×). With the default
/// [`ErrorNorm::WithPartials`] the dual solves take about `s = 1.5` times
/// the primal's steps (their control measures the partials too), `s = 1`
/// with [`ErrorNorm::ValuesOnly`].
///
/// * **Forward** with `d` directions: `⌈⌈d / N⌉ / threads⌉ · s · (15 + N) / 10`,
///   passes of `N` = [`chunk_width`] lanes (8 or 16) in parallel on rayon's
///   threads.
/// * **Adjoint**: `s · (1.5 + ⌈L / 16⌉ · 3.1 + w)`: the forward solve in
///   `Dual64`, then per stage of the backward sweep `⌈L / 16⌉` evaluations of
///   16 lanes, where `L` = states + outputs of slots with weights + physical
///   parameters asked for, and `w = 1` for the backpropagation through the
///   slots when the directions include slot weights (0 otherwise). For the
///   grey-box vehicle (8 states, 232 weights, 2 outputs) this gives 8.4, the
///   adjoint's measured 8.4× its primal solve.
///
/// `Auto` takes the cheaper, Forward on a tie, and Forward whenever the
/// adjoint cannot run the problem: a solver other than Tsit5, or a slot
/// with weights inside an algebraic loop. So few parameters go forward
/// (3 directions on one state: 3.5 against 6.9) and a network's weights go
/// adjoint (232 weights on 2 threads: 37 against 8.4), unless there are
/// enough threads to run the forward passes side by side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// Forward mode: passes of `width` seeded directions (1, 2, 4, 8 or 16)
    /// in parallel, beside the `f64` solve whose loss is the value.
    Forward {
        /// Directions per pass.
        width: usize,
    },
    /// The discrete adjoint of Tsit5 ([`super::adjoint`]): one forward
    /// solve and one backward sweep, whatever the number of directions.
    Adjoint,
    /// Whichever the cost model above makes cheaper; [`Gradient::method`]
    /// says which ran.
    #[default]
    Auto,
}

/// A simulation over a span with its options, for sensitivities: built by
/// [`Simulation::problem`](crate::Simulation::problem).
///
/// It holds the resolved flat parameter vector (physical parameters, then
/// slot weights) and the initial values set by name at the time it was
/// built; `init` expressions of the states not set are differentiated
/// through the parameters.
#[derive(Debug, Clone)]
pub struct SensitivityProblem<'a, M, S> {
    model: &'a M,
    slots: &'a S,
    p: Vec<f64>,
    init: Vec<Option<f64>>,
    t0: f64,
    t1: f64,
    options: Options,
}

/// The lanes of a 16-lane evaluation as a cost: `(15 + 16) / 10`.
const WIDE_EVALUATION: f64 = 3.1;

/// The relative cost of a right-hand side in `Dual64`.
const DUAL_EVALUATION: f64 = 1.5;

impl<'a, M: Model, S: Slots> SensitivityProblem<'a, M, S> {
    /// The problem of `model` with `slots` at parameters `p` and initial
    /// values `init` (one per state, `None` for the model's `init`) over
    /// `[t0, t1]`; what [`Simulation::problem`](crate::Simulation::problem) builds.
    pub(crate) fn new(
        model: &'a M,
        slots: &'a S,
        p: Vec<f64>,
        init: Vec<Option<f64>>,
        t0: f64,
        t1: f64,
        options: &Options,
    ) -> Result<Self, SimError> {
        if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            return Err(SimError::InvalidOptions(format!(
                "the span [{}, {}] must be finite with t1 > t0",
                num(t0),
                num(t1)
            )));
        }
        Ok(SensitivityProblem {
            model,
            slots,
            p,
            init,
            t0,
            t1,
            options: options.clone(),
        })
    }

    /// The flat parameter vector the problem differentiates at.
    pub fn parameters(&self) -> &[f64] {
        &self.p
    }

    /// The span `(t0, t1)`.
    pub fn span(&self) -> (f64, f64) {
        (self.t0, self.t1)
    }

    /// The value and gradient of `loss` with respect to `wrt` by `method`.
    ///
    /// The loss is bound to the model first ([`Loss::bind`]: names
    /// resolved, checkpoints checked against the span); its checkpoints
    /// replace the options' `saveat`. [`Gradient::value`] is the loss of
    /// the solve at the options (see [`Method`] for each method's);
    /// [`Gradient::method`] is the method that ran.
    pub fn gradient<L: Loss>(
        &self,
        loss: &L,
        wrt: &Wrt,
        method: Method,
    ) -> Result<Gradient, GradientError>
    where
        M: Sync,
        S: Sync,
    {
        let bound = loss.bind(&LossContext::of::<M>(self.t0, self.t1))?;
        let loss = bound.as_ref().unwrap_or(loss);
        let (model, slots, p, init) = (self.model, self.slots, &self.p[..], &self.init[..]);
        let (t0, t1, opts) = (self.t0, self.t1, &self.options);
        match self.resolve(method, wrt)? {
            Method::Forward { width } => {
                gradient_of_width(model, slots, p, init, t0, t1, opts, wrt, loss, width)
            }
            // `resolve` gives Forward or Adjoint.
            Method::Adjoint | Method::Auto => {
                adjoint_gradient(model, slots, p, init, t0, t1, opts, wrt, loss)
            }
        }
    }

    /// What [`Method::Auto`] runs for `wrt` (see [`Method`] for the cost
    /// model); other methods are returned as they are, once checked.
    pub fn resolve(&self, method: Method, wrt: &Wrt) -> Result<Method, GradientError> {
        let dirs = prepare::<M>(&self.p, wrt)?;
        match method {
            Method::Forward { width } if !WIDTHS.contains(&width) => {
                Err(SimError::InvalidOptions(format!(
                    "forward mode runs {width} directions per pass; the widths are {}",
                    WIDTHS.map(|w| w.to_string()).join(", ")
                ))
                .into())
            }
            Method::Auto => Ok(self.cheapest(&dirs, rayon::current_num_threads())),
            m => Ok(m),
        }
    }

    /// The method the cost model of [`Method`] prefers for `dirs` on
    /// `threads` threads.
    fn cheapest(&self, dirs: &[Direction], threads: usize) -> Method {
        let width = if dirs.len() <= 1 {
            1
        } else {
            chunk_width(dirs.len())
        };
        let steps = match self.options.error_norm {
            ErrorNorm::WithPartials => 1.5,
            ErrorNorm::ValuesOnly => 1.0,
        };
        let forward =
            pass_rounds(dirs.len(), width, threads) as f64 * steps * (15 + width) as f64 / 10.0;
        let adjoint = self
            .adjoint_lanes(dirs)
            .map(|(lanes, weights)| {
                let backprop = if weights { 1.0 } else { 0.0 };
                steps * (DUAL_EVALUATION + lanes.div_ceil(16) as f64 * WIDE_EVALUATION + backprop)
            })
            .unwrap_or(f64::INFINITY);
        if adjoint < forward {
            Method::Adjoint
        } else {
            Method::Forward { width }
        }
    }

    /// The lanes `L` of the adjoint's evaluations for `dirs` and whether
    /// they include slot weights; `None` when the adjoint cannot run the
    /// problem (a solver other than Tsit5, a slot with weights in an
    /// algebraic loop).
    fn adjoint_lanes(&self, dirs: &[Direction]) -> Option<(usize, bool)> {
        if !matches!(self.options.solver, Solver::Tsit5) {
            return None;
        }
        let n_phys = M::PARAMETERS.len();
        let mut outputs = 0;
        for (k, info) in self.model.structure().slots.iter().enumerate() {
            let shape = self.slots.shape(k)?;
            if shape.weights > 0 {
                if info.algebraic_loop.is_some() {
                    return None;
                }
                outputs += shape.outputs;
            }
        }
        let physical = dirs
            .iter()
            .filter(|d| matches!(d, Direction::Param(i) if *i < n_phys))
            .count();
        let weights = dirs
            .iter()
            .any(|d| matches!(d, Direction::Param(i) if *i >= n_phys));
        Some((M::STATES.len() + outputs + physical, weights))
    }

    /// The states at the save times of the options (given times:
    /// `saveat` or `saveat_every`) and their sensitivities `∂x(t_k)/∂(wrt)`,
    /// by forward mode; the states come from the `f64` solve.
    pub fn trajectory_sensitivities(
        &self,
        wrt: &Wrt,
    ) -> Result<TrajectorySensitivities, GradientError>
    where
        M: Sync,
        S: Sync,
    {
        trajectory_sensitivities(
            self.model,
            self.slots,
            &self.p,
            &self.init,
            self.t0,
            self.t1,
            &self.options,
            wrt,
        )
    }

    /// The state Jacobian `∂f/∂x` of the right-hand side at `(t, x)` and the
    /// problem's parameters (`n×n`, entry `(i, j)` = `∂der(x_i)/∂x_j`).
    pub fn jacobian(&self, t: f64, x: &[f64]) -> Result<DMatrix<f64>, SimError> {
        let n = self.check_point(t, x)?;
        let mut out = vec![0.0; n * n];
        state_jacobian(self.model, self.slots, t, x, &self.p, &mut out)
            .map_err(|source| SimError::Model { t, source })?;
        Ok(DMatrix::from_row_slice(n, n, &out))
    }

    /// The parameter Jacobian `∂f/∂p` at `(t, x)` for the parameters of
    /// `wrt` (`n×m`, the columns in the order of the resolved directions);
    /// initial values in `wrt` are an error (they are not arguments of `f`).
    pub fn parameter_jacobian(
        &self,
        t: f64,
        x: &[f64],
        wrt: &Wrt,
    ) -> Result<DMatrix<f64>, SimError> {
        let n = self.check_point(t, x)?;
        let params = prepare::<M>(&self.p, wrt)?
            .into_iter()
            .map(|d| match d {
                Direction::Param(i) => Ok(i),
                Direction::Init(_) => Err(SimError::InvalidOptions(format!(
                    "the parameter Jacobian is taken with respect to parameters; {} is not one",
                    describe::<M>(d)
                ))),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut out = vec![0.0; n * params.len()];
        parameter_jacobian(self.model, self.slots, t, x, &self.p, &params, &mut out)
            .map_err(|source| SimError::Model { t, source })?;
        Ok(DMatrix::from_row_slice(n, params.len(), &out))
    }

    /// The number of states, once `(t, x)` is checked.
    fn check_point(&self, t: f64, x: &[f64]) -> Result<usize, SimError> {
        let n = M::STATES.len();
        if x.len() != n {
            return Err(SimError::Mismatch(format!(
                "a state of model {} has {n} entries ({}), but {} were given",
                M::NAME,
                M::STATES.join(", "),
                x.len()
            )));
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(SimError::InvalidOptions(format!(
                "state `{}` is {} at t = {}; a Jacobian needs a finite point",
                M::STATES[i],
                x[i],
                num(t)
            )));
        }
        Ok(n)
    }
}
