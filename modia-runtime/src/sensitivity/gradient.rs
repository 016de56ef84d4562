//! Gradients of losses of whole simulations by chunked forward mode.
//!
//! The user names what to differentiate with respect to ([`Wrt`]: entries of
//! the flat parameter vector, by name or by index, and initial values of
//! states), writes the loss once, generic over the scalar ([`Loss`]), and
//! gets the value and the gradient ([`gradient`]):
//!
//! ```
//! use modia_runtime::sensitivity::gradient::{CheckpointMse, Wrt, gradient};
//! use modia_runtime::{Options, model};
//!
//! model! {
//!     model Drag {
//!         param mass = 1.0, c = 0.5;
//!         var v(init = 10.0);
//!         equations { mass * der(v) = -c * v; }
//!     }
//! }
//!
//! let loss = CheckpointMse::new(vec![1.0, 2.0], vec![0], vec![vec![6.0], vec![3.0]])?;
//! let wrt = Wrt::params(&["mass", "c"]).and(Wrt::init(&["v"]));
//! let g = gradient(&Drag, &(), &[1.0, 0.5], &[None], 0.0, 2.0, &Options::default(), &wrt, &loss)?;
//! assert_eq!(g.gradient.len(), 3);
//! assert!(g.value > 0.0 && g.gradient[2] > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # How
//!
//! Forward mode through the solver: each pass runs the whole simulation in
//! `DualSVec64<N>` numbers with `N` seeded directions (a parameter seeded as
//! `T::with_partials(p_i, e_j)`, the others `T::constant`), so a gradient of
//! `d` directions takes `⌈d / N⌉` passes; one direction runs in `Dual64`.
//! The passes are independent and run in parallel on rayon's global thread
//! pool (`RAYON_NUM_THREADS` sets its size), which is why the model and the
//! slots must be `Sync`.
//! The initial state is computed by [`Model::initial_state`] in the dual type,
//! so `init` expressions that depend on seeded parameters carry their
//! derivatives; a state whose initial value is itself seeded starts at
//! `x0_i + ε_j`.
//!
//! # Consistency of passes
//!
//! The step-size control measures the derivative parts too
//! ([`crate::ErrorNorm::WithPartials`]), so every pass takes its own steps:
//! each pass is the exact forward-mode derivative of *its own* discretisation,
//! and the primal values of different passes agree only to the solver
//! tolerance, not to rounding. [`Gradient::value`] is the value of the first
//! pass; [`Gradient::value_spread`] is the largest difference of the loss
//! value between passes, so that the inconsistency can be seen (it is of
//! the order of the tolerance; it is 0 for one pass or for fixed-step runs).
//!
//! # Growth of sensitivities
//!
//! Non-finite partials already fail the solve ([`SimError::NonFinite`]). On
//! top of that, every saved point is checked: a partial beyond
//! [`GROWTH_BOUND`]` · (1 + |value|)` is reported as
//! [`GradientError::SensitivityGrowth`] with the time, the state and the
//! direction, since such a sensitivity is almost always an unstable
//! discretisation of the sensitivity equations rather than a real one.

use crate::error::{non_finite_cause, num};
use crate::trajectory::{Stats, Trajectory};
use crate::{Model, Options, SaveAt, Scalar, SimError, Slots, solve};
use nalgebra::DMatrix;
use num_dual::{Dual64, DualSVec64};
use rayon::prelude::*;
use std::fmt;
use std::ops::Range;

/// The number of directions per forward-mode pass that [`gradient`] and
/// [`trajectory_sensitivities`] use for `directions` directions: 8 or 16,
/// whichever the cost model `⌈passes / threads⌉ · (15 + N)` (rayon's
/// threads, passes in parallel) makes cheaper, 8 on a tie.
///
/// The model's constants come from the `grey_box` bench of `gbm-vehicle`
/// (232 network weights, 2 threads, built for x86-64-v3): 31.8 ms at
/// N = 8 (29 passes) and 23.0 ms at N = 16 (15 passes) put the cost of a
/// pass at about `a + b·N` with `a ≈ 15 b`, the part every pass pays
/// whatever its width (the values, the solver). Wider chunks measured
/// worse than the model says (N = 24: 24.7 ms, N = 32: 25.6 ms), as the
/// duals no longer fit the registers. With few directions N = 8 wins
/// because every pass takes the steps its most demanding direction needs:
/// for the vehicle's 10 physical parameters, 2 passes of 8 run side by
/// side in the time of one.
pub fn chunk_width(directions: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    let cost = |n: usize| directions.div_ceil(n).div_ceil(threads) * (15 + n);
    if cost(16) < cost(8) { 16 } else { 8 }
}

/// A partial `∂x_i/∂θ_j` at a saved point beyond `GROWTH_BOUND · (1 + |x_i|)`
/// is flagged as [`GradientError::SensitivityGrowth`].
pub const GROWTH_BOUND: f64 = 1e12;

/// One direction of differentiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Entry `i` of the flat parameter vector.
    Param(usize),
    /// The initial value of state `i`.
    Init(usize),
}

#[derive(Debug, Clone, PartialEq)]
enum Item {
    Params(Vec<String>),
    ParamRange(Range<usize>),
    AllParams,
    Init(Vec<String>),
    AllInit,
}

/// What to differentiate with respect to: a combination of parameters and
/// initial values.
///
/// Combine with [`Wrt::and`]. The directions are resolved in the order they
/// were named; an entry named twice is kept once (at its first place). The
/// gradient is ordered as [`Gradient::directions`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wrt {
    items: Vec<Item>,
}

impl Wrt {
    /// Parameters by name (entries of [`Model::PARAMETERS`]).
    pub fn params(names: &[&str]) -> Self {
        Wrt {
            items: vec![Item::Params(names.iter().map(|s| s.to_string()).collect())],
        }
    }

    /// Entries `range` of the flat parameter vector (slot weights included,
    /// which follow the physical parameters).
    pub fn param_range(range: Range<usize>) -> Self {
        Wrt {
            items: vec![Item::ParamRange(range)],
        }
    }

    /// Every entry of the flat parameter vector as passed.
    pub fn all_params() -> Self {
        Wrt {
            items: vec![Item::AllParams],
        }
    }

    /// Initial values of states by name (entries of [`Model::STATES`]).
    pub fn init(names: &[&str]) -> Self {
        Wrt {
            items: vec![Item::Init(names.iter().map(|s| s.to_string()).collect())],
        }
    }

    /// Every initial value.
    pub fn all_init() -> Self {
        Wrt {
            items: vec![Item::AllInit],
        }
    }

    /// These directions, then those of `other`.
    pub fn and(mut self, other: Wrt) -> Self {
        self.items.extend(other.items);
        self
    }

    /// The directions for model `M` with a flat parameter vector of
    /// `n_params` entries.
    pub fn resolve<M: Model>(&self, n_params: usize) -> Result<Vec<Direction>, SimError> {
        let mut out: Vec<Direction> = Vec::new();
        let mut push = |d: Direction| {
            if !out.contains(&d) {
                out.push(d);
            }
        };
        let lookup = |kind: &'static str, names: &'static [&'static str], n: &str| {
            names
                .iter()
                .position(|m| *m == n)
                .ok_or_else(|| SimError::UnknownName {
                    kind,
                    name: n.to_string(),
                    valid: names.to_vec(),
                })
        };
        for item in &self.items {
            match item {
                Item::Params(names) => {
                    for n in names {
                        push(Direction::Param(lookup("parameter", M::PARAMETERS, n)?));
                    }
                }
                Item::ParamRange(r) => {
                    if r.start > r.end || r.end > n_params {
                        return Err(SimError::InvalidOptions(format!(
                            "parameter range {}..{} is outside the {n_params} parameters",
                            r.start, r.end
                        )));
                    }
                    r.clone().for_each(|i| push(Direction::Param(i)));
                }
                Item::AllParams => (0..n_params).for_each(|i| push(Direction::Param(i))),
                Item::Init(names) => {
                    for n in names {
                        push(Direction::Init(lookup("state", M::STATES, n)?));
                    }
                }
                Item::AllInit => (0..M::STATES.len()).for_each(|i| push(Direction::Init(i))),
            }
        }
        Ok(out)
    }
}

/// A loss of a simulated trajectory, written once for every scalar type.
///
/// A closure cannot be generic over the scalar, hence a trait: the same
/// `eval` runs in `f64` (values) and in dual numbers (gradients).
pub trait Loss {
    /// The loss of `traj` (saved at [`Loss::checkpoints`] if it gives them),
    /// or why it cannot be computed from `traj` (a checkpoint that is not a
    /// save time, a state it does not have), as an error rather than a panic.
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError>;

    /// The times the loss reads. When `Some`, they replace the `saveat` of
    /// the options (so the trajectory holds exactly these points, from the
    /// dense interpolant); when `None`, the options' `saveat` is used.
    fn checkpoints(&self) -> Option<Vec<f64>> {
        None
    }

    /// Checks the loss against the model's `states` and the span `[t0, t1]`
    /// before any solve, so that a loss that cannot be evaluated fails at
    /// once, with the model's names. Accepts everything by default.
    fn check(
        &self,
        model: &'static str,
        states: &[&str],
        t0: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        let _ = (model, states, t0, t1);
        Ok(())
    }
}

/// The paper's MSE over checkpoints `C` and states `S`:
/// `1/(|C||S|) Σ_{c∈C} Σ_{s∈S} (û_s(c) − u_s(c))²`.
///
/// `targets[k][j]` is the target of state `states[j]` at `times[k]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointMse {
    /// The checkpoints `C`.
    pub times: Vec<f64>,
    /// The indices `S` of the compared states.
    pub states: Vec<usize>,
    /// `|C|` rows of `|S|` targets.
    pub targets: Vec<Vec<f64>>,
}

impl CheckpointMse {
    /// Checks the shapes ([`CheckpointMse::validate`]).
    pub fn new(
        times: Vec<f64>,
        states: Vec<usize>,
        targets: Vec<Vec<f64>>,
    ) -> Result<Self, SimError> {
        let loss = CheckpointMse {
            times,
            states,
            targets,
        };
        loss.validate()?;
        Ok(loss)
    }

    /// Checks what can be checked without the model: at least one
    /// checkpoint and one state, finite and increasing checkpoint times,
    /// one row of `states.len()` finite targets per checkpoint. The fields
    /// are public, so [`gradient`] checks again (with the model's states and
    /// the span, [`Loss::check`]).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::InvalidOptions(format!("CheckpointMse {m}")));
        let (times, targets) = (&self.times, &self.targets);
        if times.is_empty() || self.states.is_empty() {
            return bad("needs at least one checkpoint and one state".into());
        }
        if targets.len() != times.len() {
            return bad(format!(
                "has {} rows of targets for {} checkpoints",
                targets.len(),
                times.len()
            ));
        }
        if let Some(k) = targets.iter().position(|r| r.len() != self.states.len()) {
            return bad(format!(
                "target row {k} has {} entries for {} states",
                targets[k].len(),
                self.states.len()
            ));
        }
        if let Some(k) = times.iter().position(|t| !t.is_finite()) {
            return bad(format!("checkpoint time {k} is {}", times[k]));
        }
        if let Some(k) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
            return bad(format!(
                "checkpoint times must increase: time {k} is {}, after {}",
                num(times[k]),
                num(times[k - 1])
            ));
        }
        for (k, row) in targets.iter().enumerate() {
            if let Some(j) = row.iter().position(|u| !u.is_finite()) {
                return bad(format!(
                    "target of state index {} at checkpoint {k} (t = {}) is {}",
                    self.states[j],
                    num(times[k]),
                    row[j]
                ));
            }
        }
        Ok(())
    }

    /// The loss over the first `n` checkpoints only (all of them if `n`
    /// is larger; at least one), as a growing horizon uses it.
    pub fn first(&self, n: usize) -> CheckpointMse {
        let n = n.clamp(1, self.times.len());
        CheckpointMse {
            times: self.times[..n].to_vec(),
            states: self.states.clone(),
            targets: self.targets[..n].to_vec(),
        }
    }

    /// The largest deviation `max |x_s(c) − u_s(c)|` over the checkpoints
    /// and states (the paper's `d_max`), from the values of `traj`; fails
    /// as [`Loss::eval`].
    pub fn max_deviation<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<f64, SimError> {
        let mut d_max = 0.0f64;
        self.for_each_difference(traj, |d| d_max = d_max.max(d.value().abs()))?;
        Ok(d_max)
    }

    /// Calls `f` with `x_s(c) − u_s(c)` for every checkpoint and state, or
    /// fails if a checkpoint is not a save time of `traj` or a state index is
    /// beyond its states.
    fn for_each_difference<T: Scalar>(
        &self,
        traj: &Trajectory<T>,
        mut f: impl FnMut(T),
    ) -> Result<(), SimError> {
        self.validate()?;
        let n = traj.n_states();
        if let Some(&s) = self.states.iter().find(|&&s| s >= n) {
            return Err(SimError::Mismatch(format!(
                "CheckpointMse compares state index {s}, but the trajectory has {n} states"
            )));
        }
        let ts = traj.times();
        for (c, row) in self.times.iter().zip(&self.targets) {
            let k = ts.binary_search_by(|t| t.total_cmp(c)).map_err(|_| {
                SimError::Mismatch(format!(
                    "CheckpointMse checkpoint t = {} is not a save time of the trajectory \
                     (solve with saveat at the checkpoints)",
                    num(*c)
                ))
            })?;
            let x = traj.saved(k);
            for (&s, &u) in self.states.iter().zip(row) {
                f(x[s] - u);
            }
        }
        Ok(())
    }
}

impl Loss for CheckpointMse {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        let mut sum = T::zero();
        self.for_each_difference(traj, |d| sum += d * d)?;
        Ok(sum / (self.times.len() * self.states.len()) as f64)
    }

    fn checkpoints(&self) -> Option<Vec<f64>> {
        Some(self.times.clone())
    }

    /// The shapes ([`CheckpointMse::validate`]), the state indices against
    /// the model's states and the checkpoints against the span.
    fn check(
        &self,
        model: &'static str,
        states: &[&str],
        t0: f64,
        t1: f64,
    ) -> Result<(), SimError> {
        self.validate()?;
        let n = states.len();
        if let Some(&s) = self.states.iter().find(|&&s| s >= n) {
            return Err(SimError::InvalidOptions(format!(
                "CheckpointMse compares state index {s}, but model {model} has {n} state{} ({})",
                if n == 1 { "" } else { "s" },
                states.join(", ")
            )));
        }
        if let Some(k) = self.times.iter().position(|&c| c < t0 || c > t1) {
            return Err(SimError::InvalidOptions(format!(
                "CheckpointMse checkpoint {k} (t = {}) is outside the span [{}, {}]",
                num(self.times[k]),
                num(t0),
                num(t1)
            )));
        }
        Ok(())
    }
}

/// Why a gradient or a sensitivity could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum GradientError {
    /// A pass failed (see [`SimError`]), or the request was invalid.
    Sim(SimError),
    /// A sensitivity grew beyond [`GROWTH_BOUND`]` · (1 + |value|)`.
    SensitivityGrowth {
        /// Save time at which it was found first.
        t: f64,
        /// The state.
        state: &'static str,
        /// The direction, e.g. `parameter m` or `init xdot`.
        direction: String,
        /// The partial `∂state/∂direction`.
        partial: f64,
        /// The value of the state.
        value: f64,
    },
    /// The step size underflowed in a sensitivity solve because a
    /// sensitivity, not the values, dominated the error norm.
    SensitivityStepUnderflow {
        /// Which solve: a forward-mode pass or the adjoint's taped pass.
        pass: String,
        /// The direction whose sensitivity dominated, e.g. `parameter `a``.
        direction: String,
        /// Time at which the step could not be taken.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The loss, or its derivative along a direction, is NaN or infinite
    /// although the trajectory is finite (e.g. `sqrt` of a loss that is 0).
    NonFiniteGradient {
        /// `the loss` or the direction, e.g. `parameter `m``.
        what: String,
        /// The value.
        value: f64,
    },
}

impl fmt::Display for GradientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GradientError::Sim(e) => e.fmt(f),
            GradientError::SensitivityGrowth {
                t,
                state,
                direction,
                partial,
                value,
            } => write!(
                f,
                "the sensitivity of state `{state}` to {direction} grew to {partial:e} at t = {} \
                 (state value {value:e}); the sensitivity equations are probably integrated \
                 unstably (tighten the tolerances or use a stiff solver)",
                num(*t)
            ),
            GradientError::SensitivityStepUnderflow {
                pass,
                direction,
                t,
                h,
            } => write!(
                f,
                "step size underflow at t = {} (h = {h:e}) in {pass}: the error norm was dominated \
                 by the sensitivity to {direction}, not by the values. Try ErrorNorm::ValuesOnly \
                 (steps chosen for the values; check the gradient against a tighter tolerance), \
                 the adjoint (sensitivity::adjoint::adjoint_gradient, one pass steered along a \
                 random combination of the directions), or a looser atol (the partials are \
                 measured with the states' atol)",
                num(*t)
            ),
            GradientError::NonFiniteGradient { what, value } => write!(
                f,
                "the derivative of the loss with respect to {what} is {} (the trajectory is finite; \
                 check the loss where it is evaluated)",
                non_finite_cause(*value)
            ),
        }
    }
}

impl std::error::Error for GradientError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            GradientError::Sim(e) => Some(e),
            GradientError::SensitivityGrowth { .. }
            | GradientError::SensitivityStepUnderflow { .. }
            | GradientError::NonFiniteGradient { .. } => None,
        }
    }
}

impl From<SimError> for GradientError {
    fn from(e: SimError) -> Self {
        GradientError::Sim(e)
    }
}

/// The value and the gradient of a loss.
#[derive(Debug, Clone, PartialEq)]
pub struct Gradient {
    /// The loss, from the first pass.
    pub value: f64,
    /// `∂loss/∂direction` for each of [`Gradient::directions`].
    pub gradient: Vec<f64>,
    /// The resolved directions, in the order of the gradient.
    pub directions: Vec<Direction>,
    /// Number of forward-mode passes (solves) run.
    pub passes: usize,
    /// Largest `|value of pass k − value of pass 1|` (0 for one pass).
    pub value_spread: f64,
    /// Work of all passes together.
    pub stats: Stats,
    /// Work of each pass.
    pub pass_stats: Vec<Stats>,
}

/// Saved states and their sensitivities `∂x(t_k)/∂(wrt)`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectorySensitivities {
    /// The save times `t_k`.
    pub times: Vec<f64>,
    /// The states at each save time (from the first pass).
    pub states: Vec<Vec<f64>>,
    /// At each save time, the `n_states × n_directions` matrix of
    /// `∂x_i(t_k)/∂direction_j`.
    pub sensitivities: Vec<DMatrix<f64>>,
    /// The resolved directions (the columns).
    pub directions: Vec<Direction>,
    /// Number of forward-mode passes run.
    pub passes: usize,
    /// Largest difference of a saved state between passes.
    pub value_spread: f64,
    /// Work of all passes together.
    pub stats: Stats,
}

/// A direction for a message: "parameter `m`" or "the initial value of `x`".
pub(crate) fn describe<M: Model>(d: Direction) -> String {
    match d {
        Direction::Param(i) => match M::PARAMETERS.get(i) {
            Some(n) => format!("parameter `{n}`"),
            None => format!("parameter entry {i}"),
        },
        Direction::Init(i) => format!("the initial value of `{}`", M::STATES[i]),
    }
}

/// What every pass solves: the arguments the public functions share.
struct Problem<'a, M, S> {
    model: &'a M,
    slots: &'a S,
    p: &'a [f64],
    init: &'a [Option<f64>],
    t0: f64,
    t1: f64,
}

impl<'a, M: Model, S: Slots> Problem<'a, M, S> {
    fn new(
        model: &'a M,
        slots: &'a S,
        p: &'a [f64],
        init: &'a [Option<f64>],
        t0: f64,
        t1: f64,
    ) -> Self {
        Problem {
            model,
            slots,
            p,
            init,
            t0,
            t1,
        }
    }

    /// Runs one pass in `T` with `dirs` (at most `T::PARTIALS`) seeded.
    fn pass<T: Scalar>(
        &self,
        opts: &Options,
        dirs: &[Direction],
    ) -> Result<Trajectory<T>, GradientError> {
        let Problem {
            model,
            slots,
            p,
            init,
            t0,
            t1,
        } = *self;
        let n = M::STATES.len();
        check_init::<M>(init)?;
        let mut seed = vec![0.0; dirs.len()];
        let mut seeded = |j: usize, v: f64| {
            seed.iter_mut().for_each(|s| *s = 0.0);
            seed[j] = 1.0;
            T::with_partials(v, &seed)
        };
        let mut pt: Vec<T> = p.iter().map(|&v| T::constant(v)).collect();
        for (j, d) in dirs.iter().enumerate() {
            if let Direction::Param(i) = *d {
                pt[i] = seeded(j, p[i]);
            }
        }
        let mut x0 = vec![T::zero(); n];
        model.initial_state(&pt, &mut x0);
        for (x, given) in x0.iter_mut().zip(init) {
            if let Some(v) = given {
                *x = T::constant(*v);
            }
        }
        for (j, d) in dirs.iter().enumerate() {
            if let Direction::Init(i) = *d {
                x0[i] = seeded(j, x0[i].value());
            }
        }
        let x0_values: Vec<f64> = x0.iter().map(|x| x.value()).collect();
        model
            .check_initial(t0, &x0_values, p, slots)
            .map_err(|source| SimError::Model { t: t0, source })?;
        let traj = solve(model, slots, &pt, &x0, t0, t1, opts).map_err(|e| {
            let pass = match dirs.first() {
                Some(&d) => format!(
                    "the forward-mode pass of {} direction(s) from {}",
                    dirs.len(),
                    describe::<M>(d)
                ),
                None => "the solve".into(),
            };
            underflow_in(e, &pass, |j| describe::<M>(dirs[j]))
        })?;
        check_growth::<M, T>(&traj, dirs)?;
        Ok(traj)
    }

    /// One forward-mode pass per chunk of `N` directions, run in parallel
    /// on rayon's thread pool; then `f` is applied to each pass's
    /// trajectory in chunk order, with the chunk's directions and offset.
    /// The first failing pass in chunk order gives the error.
    fn chunked<const N: usize>(
        &self,
        opts: &Options,
        dirs: &[Direction],
        mut f: impl FnMut(usize, &[Direction], &Trajectory<DualSVec64<N>>),
    ) -> Result<Vec<Stats>, GradientError>
    where
        M: Sync,
        S: Sync,
    {
        assert!(N > 0, "a chunk must hold at least one direction");
        let passes: Vec<_> = dirs
            .par_chunks(N)
            .map(|chunk| self.pass::<DualSVec64<N>>(opts, chunk))
            .collect();
        let mut stats = Vec::with_capacity(passes.len());
        for (c, (chunk, traj)) in dirs.chunks(N).zip(passes).enumerate() {
            let traj = traj?;
            f(c * N, chunk, &traj);
            stats.push(traj.stats());
        }
        Ok(stats)
    }

    /// A gradient from a single pass in `T`, which seeds every direction.
    fn single_pass<T: Scalar, L: Loss>(
        &self,
        opts: &Options,
        dirs: Vec<Direction>,
        loss: &L,
    ) -> Result<Gradient, GradientError> {
        let traj = self.pass::<T>(opts, &dirs)?;
        let l = loss.eval(&traj)?;
        finished::<M>(Gradient {
            value: l.value(),
            gradient: (0..dirs.len()).map(|j| l.partial(j)).collect(),
            directions: dirs,
            passes: 1,
            value_spread: 0.0,
            stats: traj.stats(),
            pass_stats: vec![traj.stats()],
        })
    }
}

/// A [`SimError::StepSizeUnderflow`] that a sensitivity dominated as
/// [`GradientError::SensitivityStepUnderflow`] in `pass`, with
/// `direction(j)` naming derivative part `j`; any other error as it is.
pub(crate) fn underflow_in(
    e: SimError,
    pass: &str,
    direction: impl Fn(usize) -> String,
) -> GradientError {
    match e {
        SimError::StepSizeUnderflow {
            t,
            h,
            partial: Some(j),
        } => GradientError::SensitivityStepUnderflow {
            pass: pass.to_string(),
            direction: direction(j),
            t,
            h,
        },
        e => e.into(),
    }
}

/// The growth check on the saved points and the final state.
fn check_growth<M: Model, T: Scalar>(
    traj: &Trajectory<T>,
    dirs: &[Direction],
) -> Result<(), GradientError> {
    let n = traj.n_states();
    let rows = (0..traj.len())
        .map(|k| (traj.times()[k], traj.saved(k)))
        .chain(std::iter::once((traj.final_time(), traj.final_state())));
    for (t, x) in rows {
        for (i, xi) in x.iter().enumerate().take(n) {
            let bound = GROWTH_BOUND * (1.0 + xi.value().abs());
            for (j, &d) in dirs.iter().enumerate() {
                let dj = xi.partial(j);
                if dj.abs() > bound || dj.is_nan() {
                    return Err(GradientError::SensitivityGrowth {
                        t,
                        state: M::STATES[i],
                        direction: describe::<M>(d),
                        partial: dj,
                        value: xi.value(),
                    });
                }
            }
        }
    }
    Ok(())
}

/// `g`, unless its value or an entry of its gradient is not finite.
pub(crate) fn finished<M: Model>(g: Gradient) -> Result<Gradient, GradientError> {
    if !g.value.is_finite() {
        return Err(GradientError::NonFiniteGradient {
            what: "itself (the loss value)".into(),
            value: g.value,
        });
    }
    match g.gradient.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(GradientError::NonFiniteGradient {
            what: describe::<M>(g.directions[j]),
            value: g.gradient[j],
        }),
        None => Ok(g),
    }
}

/// Checks that `init` has one entry per state.
pub(crate) fn check_init<M: Model>(init: &[Option<f64>]) -> Result<(), SimError> {
    let n = M::STATES.len();
    if init.len() == n {
        Ok(())
    } else {
        Err(SimError::InvalidOptions(format!(
            "{} initial values given; model {} has {n} states (use None for the model's init)",
            init.len(),
            M::NAME
        )))
    }
}

/// Validates the request and resolves the directions.
pub(crate) fn prepare<M: Model>(p: &[f64], wrt: &Wrt) -> Result<Vec<Direction>, SimError> {
    if p.len() < M::PARAMETERS.len() {
        return Err(SimError::InvalidOptions(format!(
            "the parameter vector has {} entries; model {} has {} parameters",
            p.len(),
            M::NAME,
            M::PARAMETERS.len()
        )));
    }
    wrt.resolve::<M>(p.len())
}

/// The options of the solves of a loss over `[t0, t1]`, once the loss is
/// checked against the model and the span ([`Loss::check`]).
pub(crate) fn loss_options<M: Model, L: Loss>(
    opts: &Options,
    loss: &L,
    t0: f64,
    t1: f64,
) -> Result<Options, SimError> {
    loss.check(M::NAME, M::STATES, t0, t1)?;
    let mut o = opts.clone().dense(false);
    if let Some(ts) = loss.checkpoints() {
        o = o.saveat(ts);
    }
    Ok(o)
}

fn sum_stats(all: &[Stats]) -> Stats {
    all.iter().fold(Stats::default(), |total, s| total + *s)
}

/// The value and gradient of `loss` of the solve of `model` from `t0` to
/// `t1`, with respect to `wrt`, by forward mode.
///
/// * `p`: the flat parameter vector (resolved, e.g. [`crate::Simulation::parameters`]).
/// * `init`: one entry per state: `None` takes the model's `init`
///   expression (differentiated through the parameters), `Some(v)` fixes
///   the initial value (as [`crate::Simulation::set_init`] does).
/// * `opts`: the solver options; the loss's [`Loss::checkpoints`] replace
///   `saveat`, and dense output is switched off.
///
/// One direction runs in `Dual64`; more run in chunks of
/// [`chunk_width`] directions ([`gradient_chunked`] to choose the width);
/// no direction at all gives the value alone from an `f64` solve. See the
/// [module docs](self) for why different passes agree only to the tolerance.
#[allow(clippy::too_many_arguments)]
pub fn gradient<M: Model + Sync, S: Slots + Sync, L: Loss>(
    model: &M,
    slots: &S,
    p: &[f64],
    init: &[Option<f64>],
    t0: f64,
    t1: f64,
    opts: &Options,
    wrt: &Wrt,
    loss: &L,
) -> Result<Gradient, GradientError> {
    let dirs = prepare::<M>(p, wrt)?;
    let o = loss_options::<M, L>(opts, loss, t0, t1)?;
    let problem = Problem::new(model, slots, p, init, t0, t1);
    match dirs.len() {
        0 => problem.single_pass::<f64, L>(&o, dirs, loss),
        1 => problem.single_pass::<Dual64, L>(&o, dirs, loss),
        d if chunk_width(d) == 16 => {
            gradient_chunked::<M, S, L, 16>(model, slots, p, init, t0, t1, opts, wrt, loss)
        }
        _ => gradient_chunked::<M, S, L, 8>(model, slots, p, init, t0, t1, opts, wrt, loss),
    }
}

/// [`gradient`] with `N` directions per pass (`DualSVec64<N>`), whatever the
/// number of directions (one direction is one pass of width `N` too).
#[allow(clippy::too_many_arguments)]
pub fn gradient_chunked<M: Model + Sync, S: Slots + Sync, L: Loss, const N: usize>(
    model: &M,
    slots: &S,
    p: &[f64],
    init: &[Option<f64>],
    t0: f64,
    t1: f64,
    opts: &Options,
    wrt: &Wrt,
    loss: &L,
) -> Result<Gradient, GradientError> {
    let dirs = prepare::<M>(p, wrt)?;
    let o = loss_options::<M, L>(opts, loss, t0, t1)?;
    let mut values = Vec::new();
    let mut grad = vec![0.0; dirs.len()];
    let problem = Problem::new(model, slots, p, init, t0, t1);
    let mut failed = None;
    let pass_stats = problem.chunked::<N>(&o, &dirs, |off, ch, tr| match loss.eval(tr) {
        Ok(l) => {
            values.push(l.value());
            for j in 0..ch.len() {
                grad[off + j] = l.partial(j);
            }
        }
        Err(e) => {
            failed.get_or_insert(e);
        }
    })?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    if pass_stats.is_empty() {
        // No direction: the value alone.
        return gradient(model, slots, p, init, t0, t1, opts, &Wrt::default(), loss);
    }
    let value = values[0];
    finished::<M>(Gradient {
        value,
        gradient: grad,
        directions: dirs,
        passes: pass_stats.len(),
        value_spread: values.iter().map(|v| (v - value).abs()).fold(0.0, f64::max),
        stats: sum_stats(&pass_stats),
        pass_stats,
    })
}

/// The sensitivities `∂x(t_k)/∂(wrt)` of the states at every save time of
/// `opts` (which must be given times, [`SaveAt::Times`] or [`SaveAt::Every`]:
/// the passes take different steps, so "every step" would not line up).
///
/// Arguments as for [`gradient`]; the dense output is switched off. Passes of
/// [`chunk_width`] directions.
#[allow(clippy::too_many_arguments)]
pub fn trajectory_sensitivities<M: Model + Sync, S: Slots + Sync>(
    model: &M,
    slots: &S,
    p: &[f64],
    init: &[Option<f64>],
    t0: f64,
    t1: f64,
    opts: &Options,
    wrt: &Wrt,
) -> Result<TrajectorySensitivities, GradientError> {
    let directions = prepare::<M>(p, wrt)?.len();
    if chunk_width(directions) == 16 {
        trajectory_sensitivities_chunked::<M, S, 16>(model, slots, p, init, t0, t1, opts, wrt)
    } else {
        trajectory_sensitivities_chunked::<M, S, 8>(model, slots, p, init, t0, t1, opts, wrt)
    }
}

/// [`trajectory_sensitivities`] with `N` directions per pass.
#[allow(clippy::too_many_arguments)]
pub fn trajectory_sensitivities_chunked<M: Model + Sync, S: Slots + Sync, const N: usize>(
    model: &M,
    slots: &S,
    p: &[f64],
    init: &[Option<f64>],
    t0: f64,
    t1: f64,
    opts: &Options,
    wrt: &Wrt,
) -> Result<TrajectorySensitivities, GradientError> {
    if opts.saveat == SaveAt::Steps {
        return Err(SimError::InvalidOptions(
            "trajectory_sensitivities needs given save times (saveat or saveat_every): \
             every pass takes its own steps"
                .into(),
        )
        .into());
    }
    let dirs = prepare::<M>(p, wrt)?;
    let n = M::STATES.len();
    let o = opts.clone().dense(false);
    let mut times = Vec::new();
    let mut states: Vec<Vec<f64>> = Vec::new();
    let mut sens: Vec<DMatrix<f64>> = Vec::new();
    let mut spread = 0.0f64;
    let problem = Problem::new(model, slots, p, init, t0, t1);
    let pass_stats = problem.chunked::<N>(&o, &dirs, |off, ch, tr| {
        if times.is_empty() && states.is_empty() {
            times = tr.times().to_vec();
            states = (0..tr.len())
                .map(|k| tr.saved(k).iter().map(|v| v.value()).collect())
                .collect();
            sens = vec![DMatrix::zeros(n, dirs.len()); tr.len()];
        }
        for k in 0..tr.len() {
            for (i, xi) in tr.saved(k).iter().enumerate() {
                spread = spread.max((xi.value() - states[k][i]).abs());
                for j in 0..ch.len() {
                    sens[k][(i, off + j)] = xi.partial(j);
                }
            }
        }
    })?;
    let mut stats = sum_stats(&pass_stats);
    if dirs.is_empty() {
        let tr = problem.pass::<f64>(&o, &[])?;
        times = tr.times().to_vec();
        states = (0..tr.len()).map(|k| tr.saved(k).to_vec()).collect();
        sens = vec![DMatrix::zeros(n, 0); tr.len()];
        stats = tr.stats();
    }
    Ok(TrajectorySensitivities {
        times,
        states,
        sensitivities: sens,
        passes: pass_stats.len().max(1),
        directions: dirs,
        value_spread: spread,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_wide_only_when_that_saves_rounds_of_passes() {
        let in_pool = |threads: usize, d: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| chunk_width(d))
        };
        // 232 weights: 15 passes of 16 beat 29 passes of 8 on 2 threads ...
        assert_eq!(in_pool(2, 232), 16);
        // ... but not when every pass of 8 has a thread of its own.
        assert_eq!(in_pool(32, 232), 8);
        // Few directions: one or two passes of 8 side by side.
        assert_eq!(in_pool(2, 10), 8);
        assert_eq!(in_pool(1, 8), 8);
    }
    use crate::Solver;
    use crate::test_models::{Linear, Oscillator, Scaled};

    /// `x(1)`: the final state of the first state.
    struct Final;
    impl Loss for Final {
        fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
            Ok(traj.final_state()[0])
        }
    }

    /// x(t) of `x' = p x + 1` from `x0`, and its partials in p and x0.
    fn linear_closed_form(p: f64, x0: f64, t: f64) -> (f64, f64, f64) {
        let e = (p * t).exp();
        let x = (x0 + 1.0 / p) * e - 1.0 / p;
        let dp = (x0 + 1.0 / p) * t * e - e / (p * p) + 1.0 / (p * p);
        (x, dp, e)
    }

    fn tight() -> Options {
        Options::default().rtol(1e-12).atol(1e-14)
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    #[test]
    fn linear_gradient_matches_the_closed_form() {
        let (p, x0) = (-0.7, 0.3);
        let (x, dp, dx0) = linear_closed_form(p, x0, 1.0);
        let wrt = Wrt::params(&["p"]).and(Wrt::init(&["x"]));
        let g = gradient(
            &Linear,
            &(),
            &[p],
            &[Some(x0)],
            0.0,
            1.0,
            &tight(),
            &wrt,
            &Final,
        )
        .unwrap();
        assert_eq!(g.directions, vec![Direction::Param(0), Direction::Init(0)]);
        assert_eq!(g.passes, 1);
        assert!(close(g.value, x, 1e-9), "{} vs {x}", g.value);
        assert!(close(g.gradient[0], dp, 1e-6), "{} vs {dp}", g.gradient[0]);
        assert!(
            close(g.gradient[1], dx0, 1e-6),
            "{} vs {dx0}",
            g.gradient[1]
        );
        // One direction: Dual64, same numbers to tolerance.
        let g1 = gradient(
            &Linear,
            &(),
            &[p],
            &[Some(x0)],
            0.0,
            1.0,
            &tight(),
            &Wrt::params(&["p"]),
            &Final,
        )
        .unwrap();
        assert!(close(g1.gradient[0], dp, 1e-6));
        // No direction: the value only.
        let g0 = gradient(
            &Linear,
            &(),
            &[p],
            &[Some(x0)],
            0.0,
            1.0,
            &tight(),
            &Wrt::default(),
            &Final,
        )
        .unwrap();
        assert!(g0.gradient.is_empty() && close(g0.value, x, 1e-9));
    }

    #[test]
    fn checkpoint_mse_gradient_matches_the_closed_form() {
        let (p, x0) = (-1.3, 0.0);
        let times = vec![0.25, 0.5, 1.0];
        let targets: Vec<Vec<f64>> = times.iter().map(|t| vec![0.1 * t]).collect();
        let loss = CheckpointMse::new(times.clone(), vec![0], targets.clone()).unwrap();
        let g = gradient(
            &Linear,
            &(),
            &[p],
            &[None],
            0.0,
            1.0,
            &tight(),
            &Wrt::all_params().and(Wrt::all_init()),
            &loss,
        )
        .unwrap();
        let (mut l, mut dl_dp, mut dl_dx0) = (0.0, 0.0, 0.0);
        for (t, u) in times.iter().zip(&targets) {
            let (x, dp, dx0) = linear_closed_form(p, x0, *t);
            l += (x - u[0]).powi(2) / 3.0;
            dl_dp += 2.0 * (x - u[0]) * dp / 3.0;
            dl_dx0 += 2.0 * (x - u[0]) * dx0 / 3.0;
        }
        assert!(close(g.value, l, 1e-8));
        assert!(
            close(g.gradient[0], dl_dp, 1e-6),
            "{} {dl_dp}",
            g.gradient[0]
        );
        assert!(close(g.gradient[1], dl_dx0, 1e-6));
    }

    /// Three directions of the oscillator: `w2`, `x(0)`, `v(0)`.
    fn oscillator_wrt() -> Wrt {
        Wrt::params(&["w2"]).and(Wrt::init(&["x", "v"]))
    }

    struct Mse2;
    impl Loss for Mse2 {
        fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
            let x = traj.final_state();
            Ok(x[0] * x[0] + x[1] * 0.5)
        }
    }

    #[test]
    fn chunked_and_single_pass_agree_to_rounding_with_fixed_steps() {
        let opts = Options::default().adaptive(false).initial_step(1e-3);
        let run2 = gradient_chunked::<_, _, _, 2>(
            &Oscillator,
            &(),
            &[1.0, 2.0],
            &[None, None],
            0.0,
            2.0,
            &opts,
            &oscillator_wrt(),
            &Mse2,
        )
        .unwrap();
        let run4 = gradient_chunked::<_, _, _, 4>(
            &Oscillator,
            &(),
            &[1.0, 2.0],
            &[None, None],
            0.0,
            2.0,
            &opts,
            &oscillator_wrt(),
            &Mse2,
        )
        .unwrap();
        assert_eq!((run2.passes, run4.passes), (2, 1));
        assert_eq!(run2.value_spread, 0.0);
        assert!((run2.value - run4.value).abs() <= 1e-12 * run4.value.abs());
        for (a, b) in run2.gradient.iter().zip(&run4.gradient) {
            assert!((a - b).abs() <= 1e-8 * b.abs().max(1e-8), "{a} vs {b}");
        }
        // Each single direction in Dual64 as well.
        for (j, name) in [(1usize, "x"), (2, "v")] {
            let g = gradient(
                &Oscillator,
                &(),
                &[1.0, 2.0],
                &[None, None],
                0.0,
                2.0,
                &opts,
                &Wrt::init(&[name]),
                &Mse2,
            )
            .unwrap();
            assert!((g.gradient[0] - run4.gradient[j]).abs() <= 1e-8 * g.gradient[0].abs());
        }
    }

    #[test]
    fn adaptive_passes_agree_to_the_tolerance_and_report_the_spread() {
        let opts = Options::default().rtol(1e-10).atol(1e-12);
        let run = |n: usize| {
            let f = match n {
                2 => gradient_chunked::<_, _, _, 2>,
                _ => gradient_chunked::<_, _, _, 4>,
            };
            f(
                &Oscillator,
                &(),
                &[1.0, 2.0],
                &[None, None],
                0.0,
                2.0,
                &opts,
                &oscillator_wrt(),
                &Mse2,
            )
            .unwrap()
        };
        let (a, b) = (run(2), run(4));
        assert_eq!(a.passes, 2);
        assert_eq!(a.pass_stats.len(), 2);
        assert!(a.value_spread < 1e-8, "spread {}", a.value_spread);
        for (x, y) in a.gradient.iter().zip(&b.gradient) {
            assert!((x - y).abs() <= 1e-7 * y.abs().max(1.0), "{x} vs {y}");
        }
        // Closed form: x = x0 cos(wt) + v0/w sin(wt), w = sqrt(w2).
        let (w, t) = (2f64.sqrt(), 2.0);
        let x = (w * t).cos();
        let v = -w * (w * t).sin();
        let dl_dx0 = 2.0 * x * (w * t).cos() + 0.5 * (-w * (w * t).sin());
        let dl_dv0 = 2.0 * x * (w * t).sin() / w + 0.5 * (w * t).cos();
        assert!(close(b.value, x * x + 0.5 * v, 1e-8));
        assert!(close(b.gradient[1], dl_dx0, 1e-6));
        assert!(close(b.gradient[2], dl_dv0, 1e-6));
    }

    #[test]
    fn trajectory_sensitivities_of_the_linear_model() {
        let (p, x0) = (-0.5, 2.0);
        let opts = tight().saveat_every(0.25);
        let s = trajectory_sensitivities_chunked::<_, _, 1>(
            &Linear,
            &(),
            &[p],
            &[Some(x0)],
            0.0,
            1.0,
            &opts,
            &Wrt::params(&["p"]).and(Wrt::init(&["x"])),
        )
        .unwrap();
        assert_eq!(s.passes, 2);
        assert_eq!(s.times.len(), 5);
        for (k, &t) in s.times.iter().enumerate() {
            let (x, dp, dx0) = linear_closed_form(p, x0, t);
            assert!(close(s.states[k][0], x, 1e-9));
            assert_eq!(s.sensitivities[k].shape(), (1, 2));
            assert!((s.sensitivities[k][(0, 0)] - dp).abs() <= 1e-8 * (1.0 + dp.abs()));
            assert!(close(s.sensitivities[k][(0, 1)], dx0, 1e-8));
        }
        assert!(s.value_spread < 1e-9);
        let e = trajectory_sensitivities(
            &Linear,
            &(),
            &[p],
            &[None],
            0.0,
            1.0,
            &tight(),
            &Wrt::all_params(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("save times"), "{e}");
        let none = trajectory_sensitivities(
            &Linear,
            &(),
            &[p],
            &[None],
            0.0,
            1.0,
            &opts,
            &Wrt::default(),
        )
        .unwrap();
        assert_eq!((none.times.len(), none.sensitivities[0].ncols()), (5, 0));
    }

    #[test]
    fn init_expressions_carry_parameter_derivatives_unless_overridden() {
        // x(1) = b a e^a: d/da = b e^a (1 + a), d/db = a e^a.
        let (a, b) = (0.4, 1.5);
        let wrt = Wrt::all_params();
        let g = gradient(
            &Scaled,
            &(),
            &[a, b],
            &[None],
            0.0,
            1.0,
            &tight(),
            &wrt,
            &Final,
        )
        .unwrap();
        assert!(close(g.gradient[0], b * a.exp() * (1.0 + a), 1e-8));
        assert!(close(g.gradient[1], a * a.exp(), 1e-8));
        // A given initial value does not depend on the parameters.
        let g = gradient(
            &Scaled,
            &(),
            &[a, b],
            &[Some(2.0)],
            0.0,
            1.0,
            &tight(),
            &wrt,
            &Final,
        )
        .unwrap();
        assert!(close(g.gradient[0], 2.0 * a.exp(), 1e-8));
        assert_eq!(g.gradient[1], 0.0);
        // Seeding the initial value replaces the parameters' dependence.
        let wrt = Wrt::all_params().and(Wrt::init(&["x"]));
        let g = gradient(
            &Scaled,
            &(),
            &[a, b],
            &[None],
            0.0,
            1.0,
            &tight(),
            &wrt,
            &Final,
        )
        .unwrap();
        assert!(close(g.gradient[0], b * a * a.exp(), 1e-8));
        assert_eq!(g.gradient[1], 0.0);
        assert!(close(g.gradient[2], a.exp(), 1e-8));
    }

    #[test]
    fn growing_sensitivities_are_flagged_with_time_state_and_direction() {
        // x' = a x, x(0) = a b with a = 30, b = 1e-20: x stays tiny up to
        // t = 1 while ∂x/∂b = a e^{a t} reaches 3e14 there.
        let opts = Options::default().saveat_every(0.5);
        let e = gradient(
            &Scaled,
            &(),
            &[30.0, 1e-20],
            &[None],
            0.0,
            2.0,
            &opts,
            &Wrt::params(&["a", "b"]),
            &Final,
        )
        .unwrap_err();
        match &e {
            GradientError::SensitivityGrowth {
                t,
                state,
                direction,
                ..
            } => {
                assert_eq!((*t, *state), (1.0, "x"));
                assert!(direction.contains("parameter `b`"), "{direction}");
            }
            other => panic!("expected SensitivityGrowth, got {other:?}"),
        }
        assert!(e.to_string().contains("state `x`"), "{e}");
    }

    #[test]
    fn a_checkpoint_loss_on_the_wrong_trajectory_is_an_error() {
        let opts = Options::default().saveat(vec![0.5, 1.0]);
        let traj = solve(&Linear, &(), &[-1.0], &[0.0], 0.0, 1.0, &opts).unwrap();
        let off_grid = CheckpointMse::new(vec![0.75], vec![0], vec![vec![0.0]]).unwrap();
        assert_eq!(
            off_grid.eval(&traj).unwrap_err(),
            SimError::Mismatch(
                "CheckpointMse checkpoint t = 0.75 is not a save time of the trajectory \
                 (solve with saveat at the checkpoints)"
                    .into()
            )
        );
        let beyond = CheckpointMse::new(vec![1.0], vec![1], vec![vec![0.0]]).unwrap();
        assert_eq!(
            beyond.max_deviation(&traj).unwrap_err().to_string(),
            "CheckpointMse compares state index 1, but the trajectory has 1 states"
        );
        let fits = CheckpointMse::new(vec![1.0], vec![0], vec![vec![0.0]]).unwrap();
        let x1 = 1.0 - (-1.0f64).exp();
        assert!((fits.eval(&traj).unwrap() - x1 * x1).abs() < 1e-6);
        assert!((fits.max_deviation(&traj).unwrap() - x1).abs() < 1e-6);
    }

    #[test]
    fn bad_requests_are_errors() {
        let e = gradient(
            &Linear,
            &(),
            &[-1.0],
            &[None],
            0.0,
            1.0,
            &tight(),
            &Wrt::params(&["q"]),
            &Final,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            GradientError::Sim(SimError::UnknownName { .. })
        ));
        let e = gradient(
            &Linear,
            &(),
            &[-1.0],
            &[None],
            0.0,
            1.0,
            &tight(),
            &Wrt::param_range(0..3),
            &Final,
        )
        .unwrap_err();
        assert!(e.to_string().contains("0..3"), "{e}");
        let e = gradient(
            &Linear,
            &(),
            &[-1.0],
            &[],
            0.0,
            1.0,
            &tight(),
            &Wrt::all_params(),
            &Final,
        )
        .unwrap_err();
        assert!(e.to_string().contains("initial values"), "{e}");
        assert!(CheckpointMse::new(vec![1.0], vec![0], vec![vec![1.0, 2.0]]).is_err());
        assert!(CheckpointMse::new(vec![], vec![0], vec![]).is_err());
        // Duplicates are kept once.
        let d = Wrt::all_params()
            .and(Wrt::params(&["p"]))
            .resolve::<Linear>(1)
            .unwrap();
        assert_eq!(d, vec![Direction::Param(0)]);
        // RK4 works too.
        let g = gradient(
            &Linear,
            &(),
            &[-1.0],
            &[None],
            0.0,
            1.0,
            &Options::default().solver(Solver::Rk4 { dt: 1e-3 }),
            &Wrt::all_params(),
            &Final,
        )
        .unwrap();
        let (_, dp, _) = linear_closed_form(-1.0, 0.0, 1.0);
        assert!(close(g.gradient[0], dp, 1e-9));
    }
}
