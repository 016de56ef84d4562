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
//! sim.set("c", 0.4)?.set_init("v", 10.0)?;
//! let prob = sim.problem(0.0, 2.0, &Options::default())?;
//! let loss = CheckpointMse::new(&["v"], vec![1.0, 2.0], vec![vec![6.0], vec![3.0]])?;
//! let wrt = Wrt::params(&["mass", "c"]).and(Wrt::init(&["v"]));
//! let g = prob.gradient(&loss, &wrt, Method::Auto)?;
//! assert_eq!(g.method, Method::Forward { width: 8 }); // three directions: one pass
//! assert!(g.value > 0.0 && g.gradient[2] > 0.0); // v above its targets: raise v(0), raise the loss
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::adjoint::adjoint_gradient;
use super::forward::{
    Passes, WIDTHS, chunk_width, gradient_of_width, pass_rounds, trajectory_sensitivities,
};
use super::gradient::{Gradient, GradientError, TrajectorySensitivities, prepare};
use super::jacobian::{parameter_jacobian, state_jacobian};
use super::loss::{Loss, LossContext};
use super::wrt::{Direction, Wrt, describe};
use crate::error::{RequestError, check_span, check_states};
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
/// * **Adjoint**: `tape + sweep`. The taped forward pass is the `f64`
///   primal (`tape = 1`) with [`ErrorNorm::ValuesOnly`] or Rodas4; with
///   [`ErrorNorm::WithPartials`] and an explicit method it runs in `Dual64`
///   (`tape = 1.5 s`) and the primal that gives the value runs beside it (+1
///   on a single thread). The backward sweep pulls each stage back through
///   the generated `Model::derivatives_vjp`, about three right-hand sides:
///   `sweep = 3 s` for Tsit5 and RK4, `6 s` for Rodas4 (two VJPs per stage
///   for its second-order terms, and transposed solves), whatever the
///   number of directions.
///
/// `Auto` takes the cheaper, Forward on a tie. So few parameters go forward
/// (3 directions on one state: 3.45 against 6.75) and a network's weights go
/// adjoint (232 weights on 2 threads: 37 against 6.75), unless there are
/// enough threads to run the forward passes side by side.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum Method {
    /// Forward mode: passes of `width` seeded directions (1, 2, 4, 8 or 16)
    /// in parallel, beside the `f64` solve whose loss is the value.
    Forward {
        /// Directions per pass.
        width: usize,
    },
    /// The discrete adjoint of the options' solver ([`super::adjoint`]):
    /// one taped forward solve and one backward sweep, whatever the number
    /// of directions; the value is the loss of the `f64` solve.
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
    /// The physical parameters set by name (`None`: the default), which
    /// decide which entries follow a differentiated parameter.
    given: Vec<Option<f64>>,
    init: Vec<Option<f64>>,
    t0: f64,
    t1: f64,
    options: Options,
}

/// What a simulation sets: the values a problem starts from.
pub(crate) struct ProblemValues {
    /// The flat parameter vector (slot weights included).
    pub p: Vec<f64>,
    /// The physical parameters set by name (`None`: the default).
    pub given: Vec<Option<f64>>,
    /// The initial values set by name (`None`: the model's `init`).
    pub init: Vec<Option<f64>>,
}

/// The relative cost of a right-hand side in `Dual64`.
const DUAL_EVALUATION: f64 = 1.5;

/// The cost of the adjoint's backward sweep through an explicit method, in
/// solves: one generated VJP per stage, about three right-hand sides.
const EXPLICIT_SWEEP: f64 = 3.0;

/// The same through Rodas4.
const RODAS4_SWEEP: f64 = 6.0;

impl<'a, M: Model, S: Slots> SensitivityProblem<'a, M, S> {
    /// The problem of `model` with `slots` at `values` over `[t0, t1]`;
    /// what [`Simulation::problem`](crate::Simulation::problem) builds.
    pub(crate) fn new(
        model: &'a M,
        slots: &'a S,
        values: ProblemValues,
        t0: f64,
        t1: f64,
        options: &Options,
    ) -> Result<Self, SimError> {
        check_span(t0, t1)?;
        let ProblemValues { p, given, init } = values;
        Ok(SensitivityProblem {
            model,
            slots,
            p,
            given,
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
        let passes = self.passes();
        let opts = &self.options;
        let (dirs, followers, all) = self.with_followers(wrt)?;
        let mut g = match self.resolve(method, &all)? {
            Method::Forward { width } => gradient_of_width(&passes, opts, &all, loss, width)?,
            // `resolve` gives Forward or Adjoint.
            Method::Adjoint | Method::Auto => adjoint_gradient(&passes, opts, &all, loss)?,
        };
        g.gradient = contract(&dirs, &followers, &g.directions, |k| g.gradient[k]);
        g.directions = dirs;
        Ok(g)
    }

    /// The directions of `wrt`; for each, the entries that follow it
    /// through their defaults (`Model::parameter_partials`); and `wrt`
    /// with those entries added, which the methods differentiate.
    #[allow(clippy::type_complexity)]
    fn with_followers(
        &self,
        wrt: &Wrt,
    ) -> Result<(Vec<Direction>, Vec<Vec<(usize, f64)>>, Wrt), SimError> {
        let dirs = prepare::<M>(&self.p, wrt)?;
        let followers: Vec<Vec<(usize, f64)>> = dirs
            .iter()
            .map(|d| match *d {
                Direction::Param(i) if i < M::PARAMETERS.len() => {
                    self.model.parameter_partials(&self.given, i)
                }
                _ => Vec::new(),
            })
            .collect();
        let all = followers
            .iter()
            .flatten()
            .fold(wrt.clone(), |all, &(j, _)| {
                all.and(Wrt::param_range(j..j + 1))
            });
        Ok((dirs, followers, all))
    }

    /// The solves of the problem, for the methods.
    fn passes(&self) -> Passes<'_, M, S> {
        Passes {
            model: self.model,
            slots: self.slots,
            p: &self.p,
            init: &self.init,
            t0: self.t0,
            t1: self.t1,
        }
    }

    /// What [`Method::Auto`] runs for `wrt` (see [`Method`] for the cost
    /// model); other methods are returned as they are, once checked.
    pub fn resolve(&self, method: Method, wrt: &Wrt) -> Result<Method, GradientError> {
        let dirs = prepare::<M>(&self.p, wrt)?;
        match method {
            Method::Forward { width } if !WIDTHS.contains(&width) => {
                Err(SimError::from(RequestError::ForwardWidth {
                    width,
                    widths: &WIDTHS,
                })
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
        let adjoint = self.adjoint_cost(threads);
        if adjoint < forward {
            Method::Adjoint
        } else {
            Method::Forward { width }
        }
    }

    /// The adjoint's cost in the model of [`Method`] on `threads` threads.
    fn adjoint_cost(&self, threads: usize) -> f64 {
        let rodas4 = matches!(self.options.solver, Solver::Rodas4);
        let probe = self.options.error_norm == ErrorNorm::WithPartials && !rodas4;
        let (steps, tape, primal) = if probe {
            let beside = if threads < 2 { 1.0 } else { 0.0 };
            (1.5, 1.5 * DUAL_EVALUATION, beside)
        } else {
            (1.0, 1.0, 0.0)
        };
        let sweep = if rodas4 { RODAS4_SWEEP } else { EXPLICIT_SWEEP };
        tape + primal + steps * sweep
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
        let (dirs, followers, all) = self.with_followers(wrt)?;
        let mut sens = trajectory_sensitivities(&self.passes(), &self.options, &all)?;
        let columns = &sens.directions;
        sens.sensitivities = (sens.sensitivities.iter())
            .map(|m| {
                let cols: Vec<_> = (0..m.nrows())
                    .map(|r| contract(&dirs, &followers, columns, |k| m[(r, k)]))
                    .collect();
                DMatrix::from_fn(m.nrows(), dirs.len(), |r, c| cols[r][c])
            })
            .collect();
        sens.directions = dirs;
        Ok(sens)
    }

    /// The state Jacobian `∂f/∂x` of the right-hand side at `(t, x)` and the
    /// problem's parameters (`n×n`, entry `(i, j)` = `∂der(x_i)/∂x_j`).
    pub fn jacobian(&self, t: f64, x: &[f64]) -> Result<DMatrix<f64>, SimError> {
        let n = self.check_point(x)?;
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
        let n = self.check_point(x)?;
        let (dirs, followers, all) = self.with_followers(wrt)?;
        let params = prepare::<M>(&self.p, &all)?
            .into_iter()
            .map(|d| match d {
                Direction::Param(i) => Ok(i),
                Direction::Init(_) => Err(RequestError::NotAParameter {
                    direction: describe::<M>(d),
                }),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut out = vec![0.0; n * params.len()];
        parameter_jacobian(self.model, self.slots, t, x, &self.p, &params, &mut out)
            .map_err(|source| SimError::Model { t, source })?;
        let columns: Vec<Direction> = params.iter().map(|&i| Direction::Param(i)).collect();
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|r| contract(&dirs, &followers, &columns, |k| out[r * params.len() + k]))
            .collect();
        Ok(DMatrix::from_fn(n, dirs.len(), |r, c| rows[r][c]))
    }

    /// The number of states, once the point `x` is checked.
    fn check_point(&self, x: &[f64]) -> Result<usize, SimError> {
        check_states::<M>("the point of the Jacobian", x.len())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFiniteInput {
                kind: "state at the point of the Jacobian",
                name: M::STATES[i].to_string(),
                value: x[i],
            });
        }
        let n = M::STATES.len();
        Ok(n)
    }
}

/// The derivative with respect to each of `dirs` from those with respect
/// to `columns` (`value(k)` for column `k`, which hold `dirs` and their
/// followers): its own plus each follower's times `∂p_j/∂p_i`.
fn contract(
    dirs: &[Direction],
    followers: &[Vec<(usize, f64)>],
    columns: &[Direction],
    value: impl Fn(usize) -> f64,
) -> Vec<f64> {
    let at = |d: Direction| {
        let k = columns.iter().position(|c| *c == d);
        value(k.expect("every direction and follower is a column"))
    };
    dirs.iter()
        .zip(followers)
        .map(|(&d, f)| {
            f.iter()
                .fold(at(d), |sum, &(j, c)| sum + c * at(Direction::Param(j)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensitivity::{CheckpointMse, FinalValue, GROWTH_BOUND};
    use crate::test_models::{Linear, Oscillator, Scaled};
    use crate::{Simulation, Trajectory};

    fn tight() -> Options {
        Options::default().rtol(1e-12).atol(1e-14)
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    /// x(t) of `x' = p x + 1` from `x0`, and its partials in p and x0.
    fn linear_closed_form(p: f64, x0: f64, t: f64) -> (f64, f64, f64) {
        let e = (p * t).exp();
        let x = (x0 + 1.0 / p) * e - 1.0 / p;
        let dp = (x0 + 1.0 / p) * t * e - e / (p * p) + 1.0 / (p * p);
        (x, dp, e)
    }

    /// The oscillator with `w2` and `v(0)` set by name.
    fn oscillator() -> Simulation<Oscillator> {
        let mut sim = Simulation::new(Oscillator);
        sim.set("w2", 2.0).unwrap().set_init("v", 0.3).unwrap();
        sim
    }

    fn oscillator_loss() -> CheckpointMse {
        let times = vec![0.5, 1.0, 2.0];
        let targets = times.iter().map(|t| vec![0.5 * t, -0.2]).collect();
        CheckpointMse::new(&["x", "v"], times, targets)
            .unwrap()
            .weighted(&[1.0, 0.5])
            .unwrap()
    }

    /// The loss of `sim` from its `f64` simulation at `opts`, computed by
    /// hand from the solution by name.
    fn simulated_loss(sim: &Simulation<Oscillator>, opts: &Options) -> f64 {
        let loss = oscillator_loss();
        let sol = sim
            .simulate(0.0, 2.0, &opts.clone().saveat(loss.times().to_vec()))
            .unwrap();
        let mut sum = 0.0;
        for (k, row) in loss.targets().iter().enumerate() {
            let (x, v) = (row[0].unwrap(), row[1].unwrap());
            sum += (sol["x"][k] - x).powi(2) + 0.5 * (sol["v"][k] - v).powi(2);
        }
        sum / 6.0
    }

    #[test]
    fn values_set_by_name_carry_over_and_match_central_differences() {
        let sim = oscillator();
        let opts = tight();
        let wrt = Wrt::params(&["w2"]).and(Wrt::init(&["v", "x"]));
        let g = sim
            .problem(0.0, 2.0, &opts)
            .unwrap()
            .gradient(&oscillator_loss(), &wrt, Method::Forward { width: 4 })
            .unwrap();
        assert!(close(g.value, simulated_loss(&sim, &opts), 1e-12));
        let h = 1e-5;
        let fd = |set: &dyn Fn(&mut Simulation<Oscillator>, f64)| {
            let (mut up, mut down) = (oscillator(), oscillator());
            set(&mut up, h);
            set(&mut down, -h);
            (simulated_loss(&up, &opts) - simulated_loss(&down, &opts)) / (2.0 * h)
        };
        let expected = [
            fd(&|s, d| {
                s.set("w2", 2.0 + d).unwrap();
            }),
            fd(&|s, d| {
                s.set_init("v", 0.3 + d).unwrap();
            }),
            fd(&|s, d| {
                s.set_init("x", 1.0 + d).unwrap();
            }),
        ];
        for (j, (a, b)) in g.gradient.iter().zip(expected).enumerate() {
            assert!(close(*a, b, 1e-6), "direction {j}: {a} vs {b}");
        }
        // A changed parameter is seen by a new problem.
        let mut changed = oscillator();
        changed.set("w2", 3.0).unwrap();
        let g3 = changed
            .problem(0.0, 2.0, &opts)
            .unwrap()
            .gradient(&oscillator_loss(), &wrt, Method::Forward { width: 4 })
            .unwrap();
        assert!(close(g3.value, simulated_loss(&changed, &opts), 1e-12));
        assert!((g3.value - g.value).abs() > 1e-3);
    }

    #[test]
    fn a_parameter_differentiates_the_defaults_that_follow_it() {
        // The oscillator reads only w2, whose default is w * w: a gradient
        // with respect to w is one through w2 (2 w ∂/∂w2), unless w2 is set.
        let mut sim = Simulation::new(Oscillator);
        sim.set("w", 1.3).unwrap();
        let opts = tight();
        let loss = oscillator_loss();
        let wrt = Wrt::params(&["w"]);
        let fd = |sim: &Simulation<Oscillator>, h: f64| {
            let (mut up, mut down) = (sim.clone(), sim.clone());
            up.set("w", 1.3 + h).unwrap();
            down.set("w", 1.3 - h).unwrap();
            (simulated_loss(&up, &opts) - simulated_loss(&down, &opts)) / (2.0 * h)
        };
        let expected = fd(&sim, 1e-5);
        assert!(expected.abs() > 0.1, "{expected}");
        let prob = sim.problem(0.0, 2.0, &opts).unwrap();
        for method in [Method::Forward { width: 1 }, Method::Adjoint] {
            let g = prob.gradient(&loss, &wrt, method).unwrap();
            assert_eq!(g.directions, [Direction::Param(0)]);
            assert!(
                close(g.gradient[0], expected, 1e-6),
                "{method:?}: {} vs {expected}",
                g.gradient[0]
            );
        }
        // The state sensitivities and ∂f/∂w: those of w2 times 2 w.
        let both = Wrt::params(&["w", "w2"]);
        let saved = sim
            .problem(0.0, 2.0, &opts.clone().saveat_every(0.5))
            .unwrap();
        let s = saved.trajectory_sensitivities(&both).unwrap();
        assert_eq!(s.sensitivities.len(), 5);
        for m in &s.sensitivities {
            for r in 0..2 {
                assert!(close(m[(r, 0)], 2.0 * 1.3 * m[(r, 1)], 1e-12) || m[(r, 0)].abs() < 1e-14);
            }
        }
        let j = prob.parameter_jacobian(0.5, &[0.3, -0.2], &both).unwrap();
        assert!(close(j[(1, 0)], -2.0 * 1.3 * 0.3, 1e-14), "{j}");
        assert!(close(j[(1, 1)], -0.3, 1e-14), "{j}");
        // w2 set: it no longer follows w, whose gradient is then 0.
        sim.set("w2", 1.69).unwrap();
        let g = sim
            .problem(0.0, 2.0, &opts)
            .unwrap()
            .gradient(&loss, &wrt, Method::Adjoint)
            .unwrap();
        assert_eq!(g.gradient[0], 0.0);
        assert_eq!(fd(&sim, 1e-5), 0.0);
    }

    #[test]
    fn every_width_and_the_adjoint_agree_on_the_steps_of_the_values() {
        let opts = Options::default()
            .rtol(1e-9)
            .atol(1e-11)
            .error_norm(ErrorNorm::ValuesOnly);
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &opts).unwrap();
        let wrt = Wrt::all_params().and(Wrt::all_init());
        let loss = oscillator_loss();
        let adjoint = prob.gradient(&loss, &wrt, Method::Adjoint).unwrap();
        assert_eq!(adjoint.method, Method::Adjoint);
        let scale = adjoint.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        for width in WIDTHS {
            let f = prob
                .gradient(&loss, &wrt, Method::Forward { width })
                .unwrap();
            assert_eq!(f.method, Method::Forward { width });
            assert_eq!(f.passes, 4usize.div_ceil(width));
            assert!(close(f.value, adjoint.value, 1e-12), "width {width}");
            assert!(f.value_spread <= 1e-12 * f.value, "width {width}");
            for (a, b) in f.gradient.iter().zip(&adjoint.gradient) {
                assert!((a - b).abs() <= 1e-10 * scale, "width {width}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn every_method_reports_the_loss_of_the_f64_solve() {
        // At a loose tolerance the dual solves take other steps than the
        // f64 solve; the value is still the f64 solve's.
        let opts = Options::default().rtol(1e-3).atol(1e-6);
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &opts).unwrap();
        let wrt = Wrt::all_params().and(Wrt::all_init());
        let primal = simulated_loss(&sim, &opts);
        let forward = |width| Method::Forward { width };
        for method in [forward(1), forward(2), forward(8), Method::Adjoint] {
            let g = prob.gradient(&oscillator_loss(), &wrt, method).unwrap();
            assert!(
                close(g.value, primal, 1e-12),
                "{method:?}: {} vs {primal}",
                g.value
            );
            if method != Method::Adjoint {
                assert!(
                    g.value_spread > 0.0,
                    "{method:?}: the passes took their own steps"
                );
            }
        }
    }

    #[test]
    fn auto_takes_forward_for_few_directions_and_says_so() {
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &Options::default()).unwrap();
        let wrt = Wrt::all_params().and(Wrt::all_init());
        let in_pool = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| prob.resolve(Method::Auto, &wrt).unwrap())
        };
        // Forward: 1 pass of 8, 1.5·23/10 = 3.45; adjoint 1.5·1.5 + 1.5·3 =
        // 6.75 (+1 for the primal on one thread).
        assert_eq!(in_pool(1), Method::Forward { width: 8 });
        assert_eq!(in_pool(2), Method::Forward { width: 8 });
        assert_eq!(prob.adjoint_cost(2), 6.75);
        assert_eq!(prob.adjoint_cost(1), 7.75);
        let g = prob
            .gradient(&oscillator_loss(), &Wrt::init(&["v"]), Method::Auto)
            .unwrap();
        assert_eq!(g.method, Method::Forward { width: 1 });
        // With many directions on one thread the adjoint is cheaper
        // (forward: 4 rounds of 16, 4·1.5·3.1 = 18.6), for every solver.
        assert_eq!(prob.cheapest(&[Direction::Init(0); 64], 1), Method::Adjoint);
        for solver in [Solver::Rk4 { dt: 0.01 }, Solver::Rodas4] {
            let other = sim
                .problem(0.0, 2.0, &Options::default().solver(solver))
                .unwrap();
            assert_eq!(
                other.cheapest(&[Direction::Param(0); 64], 1),
                Method::Adjoint
            );
            let few = other.cheapest(&[Direction::Param(0); 2], 1);
            assert!(matches!(few, Method::Forward { .. }), "{few:?}");
        }
        // Rodas4 tapes the f64 primal and sweeps twice per stage: 1 + 6.
        let rodas4 = sim
            .problem(0.0, 2.0, &Options::default().solver(Solver::Rodas4))
            .unwrap();
        assert_eq!(rodas4.adjoint_cost(1), 7.0);
        let e = prob
            .gradient(&oscillator_loss(), &wrt, Method::Forward { width: 3 })
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid sensitivity request: forward mode runs 3 directions per pass; the widths are \
             1, 2, 4, 8, 16"
        );
    }

    #[test]
    fn unknown_names_are_errors_listing_the_valid_ones() {
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &Options::default()).unwrap();
        let loss = CheckpointMse::new(&["x", "q"], vec![1.0], vec![vec![0.0, 0.0]]).unwrap();
        let e = prob
            .gradient(&loss, &Wrt::all_params(), Method::Auto)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown variable `q`; valid variable names: x, v, E, der(x), der(v)"
        );
        let e = prob
            .gradient(&FinalValue::new("E"), &Wrt::all_params(), Method::Adjoint)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid loss: `E` is an algebraic variable of model Oscillator; a final value \
             reads a state (x, v): compare E in a CheckpointMse at the end of the span"
        );
        let e = prob
            .gradient(
                &FinalValue::new("x"),
                &Wrt::params(&["omega"]),
                Method::Auto,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown parameter `omega`; valid parameter names: w, w2"
        );
        let e = prob
            .gradient(&FinalValue::new("x"), &Wrt::init(&["E"]), Method::Auto)
            .unwrap_err();
        assert_eq!(e.to_string(), "unknown state `E`; valid state names: x, v");
    }

    #[test]
    fn algebraic_variables_with_gaps_are_differentiated_through_observe() {
        // E = (v² + w2·x²)/2 reads the parameter w2 directly, and der(v)
        // = −w2·x too: the adjoint needs their direct parameter part.
        let times = vec![0.5, 1.0, 1.5, 2.0];
        let rows = vec![
            vec![Some(0.9), None],
            vec![None, Some(-1.0)],
            vec![Some(1.2), Some(-0.4)],
            vec![Some(1.0), None],
        ];
        let loss = CheckpointMse::with_gaps(&["E", "der(v)"], times.clone(), rows.clone())
            .unwrap()
            .weighted(&[1.0, 0.5])
            .unwrap();
        assert_eq!(loss.samples(), 5);
        let by_hand = |sim: &Simulation<Oscillator>| {
            let opts = tight().saveat(times.clone());
            let sol = sim.simulate(0.0, 2.0, &opts).unwrap();
            let mut sum = 0.0;
            for (k, row) in rows.iter().enumerate() {
                for (j, (name, w)) in [("E", 1.0), ("der(v)", 0.5)].iter().enumerate() {
                    if let Some(u) = row[j] {
                        sum += w * (sol[*name][k] - u).powi(2);
                    }
                }
            }
            sum / 5.0
        };
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &tight()).unwrap();
        let wrt = Wrt::params(&["w2"]).and(Wrt::init(&["v", "x"]));
        let forward = prob
            .gradient(&loss, &wrt, Method::Forward { width: 4 })
            .unwrap();
        let adjoint = prob.gradient(&loss, &wrt, Method::Adjoint).unwrap();
        assert!(close(forward.value, by_hand(&sim), 1e-10));
        assert!(close(adjoint.value, forward.value, 1e-12));
        let h = 1e-5;
        let fd = |set: &dyn Fn(&mut Simulation<Oscillator>, f64)| {
            let (mut up, mut down) = (oscillator(), oscillator());
            set(&mut up, h);
            set(&mut down, -h);
            (by_hand(&up) - by_hand(&down)) / (2.0 * h)
        };
        let expected = [
            fd(&|s, d| {
                s.set("w2", 2.0 + d).unwrap();
            }),
            fd(&|s, d| {
                s.set_init("v", 0.3 + d).unwrap();
            }),
            fd(&|s, d| {
                s.set_init("x", 1.0 + d).unwrap();
            }),
        ];
        for (j, &e) in expected.iter().enumerate() {
            let (f, a) = (forward.gradient[j], adjoint.gradient[j]);
            assert!(close(f, e, 1e-6), "forward {j}: {f} vs {e}");
            assert!(close(a, f, 1e-8), "adjoint {j}: {a} vs {f}");
        }
        // Unbound, or on a trajectory without them, the variables are an error.
        let traj = crate::solve(
            &Oscillator,
            &(),
            &[1.0, 1.0],
            &[1.0, 0.0],
            0.0,
            2.0,
            &tight().saveat(times.clone()),
        )
        .unwrap();
        let bound = loss
            .bind(&LossContext::of::<Oscillator>(0.0, 2.0))
            .unwrap()
            .unwrap();
        assert_eq!(
            bound.eval(&traj).unwrap_err().to_string(),
            "invalid loss: CheckpointMse reads algebraic variables that the trajectory does not hold; \
             evaluate it through Simulation::problem, which observes them"
        );
    }

    #[test]
    fn checkpoints_outside_the_span_are_errors() {
        let sim = oscillator();
        let prob = sim.problem(0.0, 2.0, &Options::default()).unwrap();
        for t in [-0.5, 2.5] {
            let loss = CheckpointMse::new(&["x"], vec![t], vec![vec![0.0]]).unwrap();
            for method in [Method::Adjoint, Method::Forward { width: 2 }] {
                let e = prob
                    .gradient(&loss, &Wrt::all_params(), method)
                    .unwrap_err();
                assert!(e.to_string().contains("is outside the span [0, 2]"), "{e}");
            }
        }
        assert!(sim.problem(1.0, 1.0, &Options::default()).is_err());
        assert!(sim.problem(0.0, f64::NAN, &Options::default()).is_err());
    }

    #[test]
    fn final_values_match_the_closed_form_through_init_expressions() {
        let (p, x0) = (-0.7, 0.3);
        let (x, dp, dx0) = linear_closed_form(p, x0, 1.0);
        let mut sim = Simulation::new(Linear);
        sim.set("p", p).unwrap().set_init("x", x0).unwrap();
        let prob = sim.problem(0.0, 1.0, &tight()).unwrap();
        let wrt = Wrt::params(&["p"]).and(Wrt::init(&["x"]));
        for method in [Method::Auto, Method::Adjoint] {
            let g = prob.gradient(&FinalValue::new("x"), &wrt, method).unwrap();
            assert_eq!(g.directions, vec![Direction::Param(0), Direction::Init(0)]);
            assert!(close(g.value, x, 1e-9), "{} vs {x}", g.value);
            assert!(close(g.gradient[0], dp, 1e-6), "{} vs {dp}", g.gradient[0]);
            assert!(close(g.gradient[1], dx0, 1e-6));
        }
        let g0 = prob
            .gradient(&FinalValue::new("x"), &Wrt::default(), Method::Auto)
            .unwrap();
        assert!(g0.gradient.is_empty() && close(g0.value, x, 1e-9));
        // x(1) = b a e^a of Scaled: d/da = b e^a (1 + a), d/db = a e^a,
        // unless x(0) is set by name (then d/da = x0 e^a, d/db = 0).
        let (a, b) = (0.4, 1.5);
        let mut sim = Simulation::new(Scaled);
        sim.set("a", a).unwrap().set("b", b).unwrap();
        let g = sim
            .problem(0.0, 1.0, &tight())
            .unwrap()
            .gradient(&FinalValue::new("x"), &Wrt::all_params(), Method::Auto)
            .unwrap();
        assert!(close(g.gradient[0], b * a.exp() * (1.0 + a), 1e-8));
        assert!(close(g.gradient[1], a * a.exp(), 1e-8));
        sim.set_init("x", 2.0).unwrap();
        let g = sim
            .problem(0.0, 1.0, &tight())
            .unwrap()
            .gradient(&FinalValue::new("x"), &Wrt::all_params(), Method::Auto)
            .unwrap();
        assert!(close(g.gradient[0], 2.0 * a.exp(), 1e-8));
        assert_eq!(g.gradient[1], 0.0);
    }

    #[test]
    fn trajectory_sensitivities_of_the_linear_model() {
        let (p, x0) = (-0.5, 2.0);
        let mut sim = Simulation::new(Linear);
        sim.set("p", p).unwrap().set_init("x", x0).unwrap();
        let prob = sim.problem(0.0, 1.0, &tight().saveat_every(0.25)).unwrap();
        let s = prob
            .trajectory_sensitivities(&Wrt::params(&["p"]).and(Wrt::init(&["x"])))
            .unwrap();
        assert_eq!((s.passes, s.times.len()), (1, 5));
        for (k, &t) in s.times.iter().enumerate() {
            let (x, dp, dx0) = linear_closed_form(p, x0, t);
            assert!(close(s.states[k][0], x, 1e-9));
            assert_eq!(s.sensitivities[k].shape(), (1, 2));
            assert!((s.sensitivities[k][(0, 0)] - dp).abs() <= 1e-8 * (1.0 + dp.abs()));
            assert!(close(s.sensitivities[k][(0, 1)], dx0, 1e-8));
        }
        assert!(s.value_spread < 1e-9);
        let every_step = sim.problem(0.0, 1.0, &tight()).unwrap();
        let e = every_step
            .trajectory_sensitivities(&Wrt::all_params())
            .unwrap_err();
        assert!(e.to_string().contains("save times"), "{e}");
        let none = prob.trajectory_sensitivities(&Wrt::default()).unwrap();
        assert_eq!((none.times.len(), none.sensitivities[0].ncols()), (5, 0));
    }

    #[test]
    fn growing_sensitivities_are_flagged_with_time_state_and_direction() {
        // x' = a x, x(0) = a b with a = 30, b = 1e-20: x stays tiny up to
        // t = 1 while ∂x/∂b = a e^{a t} reaches 3e14 there.
        let mut sim = Simulation::new(Scaled);
        sim.set("a", 30.0).unwrap().set("b", 1e-20).unwrap();
        let prob = sim
            .problem(0.0, 2.0, &Options::default().saveat_every(0.5))
            .unwrap();
        let e = prob
            .trajectory_sensitivities(&Wrt::params(&["a", "b"]))
            .unwrap_err();
        match &e {
            GradientError::SensitivityGrowth {
                t,
                state,
                direction,
                partial,
                value,
            } => {
                assert_eq!((*t, *state), (1.0, "x"));
                assert!(direction.contains("parameter `b`"), "{direction}");
                assert!(partial.abs() > GROWTH_BOUND * (1.0 + value.abs()));
            }
            other => panic!("expected SensitivityGrowth, got {other:?}"),
        }
        assert!(e.to_string().contains("state `x`"), "{e}");
    }

    #[test]
    fn jacobians_at_a_point() {
        let sim = oscillator();
        let prob = sim.problem(0.0, 1.0, &Options::default()).unwrap();
        let j = prob.jacobian(0.3, &[0.5, -1.0]).unwrap();
        assert_eq!(j, DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, 0.0]));
        let jp = prob
            .parameter_jacobian(0.3, &[0.5, -1.0], &Wrt::params(&["w2", "w"]))
            .unwrap();
        assert_eq!(jp, DMatrix::from_row_slice(2, 2, &[0.0, 0.0, -0.5, 0.0]));
        let e = prob.jacobian(0.3, &[0.5]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid input: the point of the Jacobian has 1 entries; model Oscillator has 2 \
             states (x, v)"
        );
        assert_eq!(
            prob.jacobian(0.3, &[f64::NAN, 0.0])
                .unwrap_err()
                .to_string(),
            "the state at the point of the Jacobian `x` is NaN; it must be finite"
        );
        let e = prob
            .parameter_jacobian(0.3, &[0.5, -1.0], &Wrt::init(&["v"]))
            .unwrap_err();
        assert!(e.to_string().contains("the initial value of `v`"), "{e}");
    }

    /// A loss that reads nothing by name is evaluated as it is.
    struct SumOfFinalStates;
    impl Loss for SumOfFinalStates {
        fn eval<T: crate::Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
            Ok(traj.final_state().iter().fold(T::zero(), |s, x| s + *x))
        }
    }

    #[test]
    fn a_loss_without_names_needs_no_binding() {
        let sim = oscillator();
        let prob = sim.problem(0.0, 1.0, &tight()).unwrap();
        let wrt = Wrt::init(&["x", "v"]);
        let sum = prob
            .gradient(&SumOfFinalStates, &wrt, Method::Auto)
            .unwrap();
        let x = prob
            .gradient(&FinalValue::new("x"), &wrt, Method::Auto)
            .unwrap();
        let v = prob
            .gradient(&FinalValue::new("v"), &wrt, Method::Auto)
            .unwrap();
        assert!(close(sum.value, x.value + v.value, 1e-12));
        for j in 0..2 {
            assert!(close(sum.gradient[j], x.gradient[j] + v.gradient[j], 1e-10));
        }
    }
}
