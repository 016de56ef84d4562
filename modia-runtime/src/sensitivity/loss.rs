//! Losses of simulated trajectories, written once for every scalar type and
//! naming the variables they read: the paper's checkpoint MSE
//! ([`CheckpointMse`]) and the value of a state at the end of the span
//! ([`FinalValue`]).
//!
//! A loss names variables; a trajectory holds states by index. The
//! [`SensitivityProblem`](super::SensitivityProblem) binds a loss to its
//! model ([`Loss::bind`]) before any solve: names are resolved against the
//! model's [`Model::STATES`](crate::Model::STATES) and
//! [`Model::VARIABLES`](crate::Model::VARIABLES) (an unknown name is an
//! error listing the valid ones) and the checkpoints are checked against the
//! span. A [`CheckpointMse`] may read algebraic variables too: the problem
//! computes them at the save points with the model's `observe`, in the
//! solve's number type, and the adjoint pulls their adjoints back through
//! `observe` ([`Loss::observed`]); a [`FinalValue`] reads a state.

use crate::error::{LossError, lookup};
use crate::trajectory::Trajectory;
use crate::{Model, Scalar, SimError};

/// What a loss is bound to: the model's names and the span of the solves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossContext {
    /// [`Model::NAME`](crate::Model::NAME).
    pub model: &'static str,
    /// [`Model::STATES`](crate::Model::STATES): the trajectory's states, in order.
    pub states: &'static [&'static str],
    /// [`Model::VARIABLES`](crate::Model::VARIABLES), to tell an algebraic
    /// variable from an unknown name.
    pub variables: &'static [&'static str],
    /// Start of the span.
    pub t0: f64,
    /// End of the span.
    pub t1: f64,
}

impl LossContext {
    /// The context of model `M` over `[t0, t1]`.
    pub fn of<M: Model>(t0: f64, t1: f64) -> Self {
        LossContext {
            model: M::NAME,
            states: M::STATES,
            variables: M::VARIABLES,
            t0,
            t1,
        }
    }

    /// The index of state `name`, or an error: [`SimError::UnknownName`]
    /// listing the states, or, for an algebraic variable of the model, a
    /// message saying that a final value reads states only.
    pub fn state(&self, name: &str) -> Result<usize, SimError> {
        if let Some(i) = self.states.iter().position(|s| *s == name) {
            return Ok(i);
        }
        if self.variables.contains(&name) {
            return Err(LossError::AlgebraicFinalValue {
                name: name.to_string(),
                model: self.model,
                states: self.states,
            }
            .into());
        }
        lookup("state", self.states, name)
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

    /// Binds the loss to a model and a span before any solve, so that a loss
    /// that cannot be evaluated fails at once, with the model's names:
    /// `Some(bound)` is the loss to evaluate (names resolved to state
    /// indices), `None` means `self` is evaluated as it is (the default,
    /// for losses that need no names).
    fn bind(&self, context: &LossContext) -> Result<Option<Self>, SimError>
    where
        Self: Sized,
    {
        let _ = context;
        Ok(None)
    }

    /// The algebraic variables the loss reads (indices into
    /// [`Model::VARIABLES`](crate::Model::VARIABLES)), once bound: the
    /// sensitivity layer computes them at the save points with the model's
    /// `observe` and attaches them to the trajectory
    /// ([`Trajectory::observed`]), differentiated through the parameters
    /// and states. None by default.
    fn observed(&self) -> Vec<usize> {
        Vec::new()
    }
}

/// Where a loss reads one of its variables.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Source {
    /// State `i` of the trajectory.
    State(usize),
    /// Entry `j` of the trajectory's attached observed variables.
    Observed(usize),
}

/// The variables a loss reads, by name, and once bound where each is read.
#[derive(Debug, Clone, PartialEq)]
struct Variables {
    names: Vec<String>,
    sources: Option<Vec<Source>>,
    /// The algebraic variables read (indices into `Model::VARIABLES`),
    /// in the order of [`Source::Observed`].
    observed: Vec<usize>,
}

impl Variables {
    fn new(names: &[&str]) -> Self {
        Variables {
            names: names.iter().map(|s| s.to_string()).collect(),
            sources: None,
            observed: Vec::new(),
        }
    }

    /// Resolves the names: states as states; with `algebraic`, any other
    /// variable of the model through its `observe`; otherwise an algebraic
    /// variable is an error ([`LossContext::state`]).
    fn bound(&self, context: &LossContext, algebraic: bool) -> Result<Self, SimError> {
        let mut observed = Vec::new();
        let mut sources = Vec::with_capacity(self.names.len());
        for n in &self.names {
            if let Some(i) = context.states.iter().position(|s| s == n) {
                sources.push(Source::State(i));
            } else if algebraic {
                let v = lookup("variable", context.variables, n)?;
                let j = observed.iter().position(|&o| o == v).unwrap_or_else(|| {
                    observed.push(v);
                    observed.len() - 1
                });
                sources.push(Source::Observed(j));
            } else {
                sources.push(Source::State(context.state(n)?));
            }
        }
        Ok(Variables {
            names: self.names.clone(),
            sources: Some(sources),
            observed,
        })
    }

    /// Where each variable is read, or an error for a loss evaluated
    /// unbound or on a trajectory without its states or observed variables.
    fn sources<T: Scalar>(
        &self,
        loss: &'static str,
        traj: &Trajectory<T>,
    ) -> Result<&[Source], LossError> {
        let sources = self.sources.as_deref().ok_or_else(|| LossError::Unbound {
            loss,
            names: self.names.clone(),
        })?;
        let n_states = traj.n_states();
        for (j, s) in sources.iter().enumerate() {
            if let Source::State(i) = *s
                && i >= n_states
            {
                return Err(LossError::StateIndex {
                    loss,
                    variable: self.names[j].clone(),
                    index: i,
                    states: n_states,
                });
            }
        }
        if !self.observed.is_empty() && traj.observed_variables() != self.observed {
            return Err(LossError::ObservedMissing { loss });
        }
        Ok(sources)
    }
}

/// Checks the shape of a checkpoint loss: at least one checkpoint and one
/// variable, finite and increasing times, one row of `names.len()` finite
/// targets per checkpoint, and at least one target present.
fn check_targets(
    names: &[&str],
    times: &[f64],
    targets: &[Vec<Option<f64>>],
) -> Result<(), LossError> {
    let names_owned = || names.iter().map(|n| n.to_string()).collect();
    if times.is_empty() || names.is_empty() {
        return Err(LossError::Empty);
    }
    if targets.len() != times.len() {
        return Err(LossError::TargetRows {
            rows: targets.len(),
            checkpoints: times.len(),
        });
    }
    if let Some(row) = targets.iter().position(|r| r.len() != names.len()) {
        return Err(LossError::TargetRowLength {
            row,
            given: targets[row].len(),
            names: names_owned(),
        });
    }
    if let Some(index) = times.iter().position(|t| !t.is_finite()) {
        return Err(LossError::CheckpointNotFinite {
            index,
            t: times[index],
        });
    }
    if let Some(index) = (1..times.len()).find(|&k| times[k] <= times[k - 1]) {
        return Err(LossError::CheckpointsNotIncreasing {
            index,
            t: times[index],
            previous: times[index - 1],
        });
    }
    for (checkpoint, row) in targets.iter().enumerate() {
        for (j, u) in row.iter().enumerate() {
            if let Some(value) = u.filter(|u| !u.is_finite()) {
                return Err(LossError::TargetNotFinite {
                    variable: names[j].to_string(),
                    checkpoint,
                    t: times[checkpoint],
                    value,
                });
            }
        }
    }
    if targets.iter().flatten().all(Option::is_none) {
        return Err(LossError::NoTargets {
            names: names_owned(),
        });
    }
    Ok(())
}

/// The paper's MSE over checkpoints `C` and variables `S`, each variable
/// weighted: `1/(|C||S|) Σ_{c∈C} Σ_{s∈S} w_s (û_s(c) − u_s(c))²` (every
/// `w_s = 1` unless [`CheckpointMse::weighted`]).
///
/// `targets[k][j]` is the target of variable `names[j]` at `times[k]`. A
/// variable is a state or any algebraic variable of the model (computed by
/// the model's `observe` at the checkpoints, and differentiated through
/// it). With [`CheckpointMse::with_gaps`] a target may be missing: the sum
/// skips it and the mean is over the targets present.
///
/// ```
/// use modia_runtime::CheckpointMse;
/// let loss = CheckpointMse::new(&["x", "y"], vec![0.5, 1.0], vec![vec![1.0, 2.0], vec![0.5, 1.5]])?
///     .weighted(&[1.0, 0.25])?;
/// assert_eq!(loss.times(), &[0.5, 1.0]);
/// // Shapes are checked at once; names when the problem binds the loss.
/// assert!(CheckpointMse::new(&["x"], vec![1.0, 0.5], vec![vec![0.0], vec![0.0]]).is_err());
/// // A missing sample is skipped, not compared with zero.
/// let gaps = CheckpointMse::with_gaps(&["x"], vec![0.5, 1.0], vec![vec![None], vec![Some(2.0)]])?;
/// assert_eq!(gaps.samples(), 1);
/// # Ok::<(), modia_runtime::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointMse {
    times: Vec<f64>,
    variables: Variables,
    targets: Vec<Vec<Option<f64>>>,
    weights: Vec<f64>,
}

impl CheckpointMse {
    /// The MSE of the variables `names` against `targets` at `times`.
    ///
    /// Fails unless there is at least one checkpoint and one name, the
    /// times are finite and increasing, and there is one row of
    /// `names.len()` finite targets per checkpoint.
    pub fn new(names: &[&str], times: Vec<f64>, targets: Vec<Vec<f64>>) -> Result<Self, SimError> {
        let rows = targets
            .into_iter()
            .map(|r| r.into_iter().map(Some).collect())
            .collect();
        Self::with_gaps(names, times, rows)
    }

    /// The same with missing targets (`None`), which the loss skips.
    ///
    /// Fails as [`CheckpointMse::new`], and if no target is present.
    pub fn with_gaps(
        names: &[&str],
        times: Vec<f64>,
        targets: Vec<Vec<Option<f64>>>,
    ) -> Result<Self, SimError> {
        check_targets(names, &times, &targets)?;
        Ok(CheckpointMse {
            times,
            variables: Variables::new(names),
            targets,
            weights: vec![1.0; names.len()],
        })
    }

    /// The same loss with variable `names[j]` weighted by `weights[j]`
    /// (finite, not negative), e.g. to balance variables of different
    /// scales (`1/σ²` for a noise level σ, `1/scale²` for a normalised MSE).
    pub fn weighted(mut self, weights: &[f64]) -> Result<Self, SimError> {
        let names = &self.variables.names;
        if weights.len() != names.len() {
            return Err(LossError::WeightCount {
                names: names.clone(),
                given: weights.len(),
            }
            .into());
        }
        if let Some(j) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(LossError::Weight {
                variable: names[j].clone(),
                value: weights[j],
            }
            .into());
        }
        self.weights = weights.to_vec();
        Ok(self)
    }

    /// The checkpoints `C`.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The compared variables `S`, by name.
    pub fn names(&self) -> &[String] {
        &self.variables.names
    }

    /// `|C|` rows of `|S|` targets, `None` where a sample is missing.
    pub fn targets(&self) -> &[Vec<Option<f64>>] {
        &self.targets
    }

    /// The weight of each variable.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The number of targets present: the mean's denominator.
    pub fn samples(&self) -> usize {
        self.targets
            .iter()
            .flatten()
            .filter(|u| u.is_some())
            .count()
    }

    /// The loss over the first `n` checkpoints only (all of them if `n`
    /// is larger; at least one), as a growing horizon uses it.
    pub fn first(&self, n: usize) -> CheckpointMse {
        let n = n.clamp(1, self.times.len());
        CheckpointMse {
            times: self.times[..n].to_vec(),
            variables: self.variables.clone(),
            targets: self.targets[..n].to_vec(),
            weights: self.weights.clone(),
        }
    }

    /// The weighted sum of squared differences over the targets present
    /// (the MSE times [`CheckpointMse::samples`]); fails as [`Loss::eval`].
    pub fn sum_of_squares<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        let mut sum = T::zero();
        self.for_each_difference(traj, |j, d| sum += d * d * self.weights[j])?;
        Ok(sum)
    }

    /// The largest deviation `max |x_s(c) − u_s(c)|` over the checkpoints
    /// and variables (the paper's `d_max`, unweighted), from the values of
    /// `traj`; fails as [`Loss::eval`].
    pub fn max_deviation<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<f64, SimError> {
        let mut d_max = 0.0f64;
        self.for_each_difference(traj, |_, d| d_max = d_max.max(d.value().abs()))?;
        Ok(d_max)
    }

    /// Calls `f` with `j` and `x_s(c) − u_s(c)` for every target present
    /// of variable `s = names[j]`, or fails if the loss is not bound or a
    /// checkpoint is not a save time of `traj`.
    fn for_each_difference<T: Scalar>(
        &self,
        traj: &Trajectory<T>,
        mut f: impl FnMut(usize, T),
    ) -> Result<(), SimError> {
        let sources = self.variables.sources("CheckpointMse", traj)?;
        let ts = traj.times();
        for (c, row) in self.times.iter().zip(&self.targets) {
            let k = ts
                .binary_search_by(|t| t.total_cmp(c))
                .map_err(|_| LossError::NotASaveTime { t: *c })?;
            let (x, y) = (traj.saved(k), traj.observed(k));
            for (j, (&s, u)) in sources.iter().zip(row).enumerate() {
                if let Some(u) = *u {
                    let v = match s {
                        Source::State(i) => x[i],
                        Source::Observed(i) => y[i],
                    };
                    f(j, v - u);
                }
            }
        }
        Ok(())
    }
}

impl Loss for CheckpointMse {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        Ok(self.sum_of_squares(traj)? / self.samples() as f64)
    }

    fn checkpoints(&self) -> Option<Vec<f64>> {
        Some(self.times.clone())
    }

    fn observed(&self) -> Vec<usize> {
        self.variables.observed.clone()
    }

    /// Resolves the names and checks the checkpoints against the span.
    fn bind(&self, context: &LossContext) -> Result<Option<Self>, SimError> {
        let variables = self.variables.bound(context, true)?;
        let (t0, t1) = (context.t0, context.t1);
        if let Some(index) = self.times.iter().position(|&c| !(t0..=t1).contains(&c)) {
            return Err(LossError::CheckpointOutsideSpan {
                index,
                t: self.times[index],
                t0,
                t1,
            }
            .into());
        }
        Ok(Some(CheckpointMse {
            variables,
            ..self.clone()
        }))
    }
}

/// The value of one state at the end of the span, `x(t1)`: the loss of a
/// sensitivity of the final state.
#[derive(Debug, Clone, PartialEq)]
pub struct FinalValue {
    variables: Variables,
}

impl FinalValue {
    /// The final value of state `name`.
    pub fn new(name: &str) -> Self {
        FinalValue {
            variables: Variables::new(&[name]),
        }
    }
}

impl Loss for FinalValue {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        match self.variables.sources("FinalValue", traj)?[0] {
            Source::State(i) => Ok(traj.final_state()[i]),
            Source::Observed(_) => unreachable!("a FinalValue binds states only"),
        }
    }

    fn bind(&self, context: &LossContext) -> Result<Option<Self>, SimError> {
        Ok(Some(FinalValue {
            variables: self.variables.bound(context, false)?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::Oscillator;
    use crate::{Options, solve};

    fn context(t0: f64, t1: f64) -> LossContext {
        LossContext::of::<Oscillator>(t0, t1)
    }

    fn message(r: Result<CheckpointMse, SimError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn bad_checkpoints_and_targets_are_errors_naming_them() {
        let row = |v: f64| vec![v, v];
        let names = ["x", "v"];
        assert_eq!(
            message(CheckpointMse::new(
                &names,
                vec![1.0, 0.5],
                vec![row(0.0), row(0.0)]
            )),
            "invalid loss: CheckpointMse checkpoint times must increase: time 1 is 0.5, after 1"
        );
        assert_eq!(
            message(CheckpointMse::new(
                &names,
                vec![0.5, 0.5],
                vec![row(0.0), row(0.0)]
            )),
            "invalid loss: CheckpointMse checkpoint times must increase: time 1 is 0.5, after 0.5"
        );
        assert_eq!(
            message(CheckpointMse::new(&names, vec![0.5, 1.0], vec![row(0.0)])),
            "invalid loss: CheckpointMse has 1 rows of targets for 2 checkpoints"
        );
        assert_eq!(
            message(CheckpointMse::new(&names, vec![1.0], vec![vec![0.0]])),
            "invalid loss: CheckpointMse target row 0 has 1 entries for 2 variables (x, v)"
        );
        assert_eq!(
            message(CheckpointMse::new(&names, vec![f64::NAN], vec![row(0.0)])),
            "invalid loss: CheckpointMse checkpoint time 0 is NaN"
        );
        assert_eq!(
            message(CheckpointMse::new(
                &names,
                vec![1.0],
                vec![vec![0.0, f64::INFINITY]]
            )),
            "invalid loss: CheckpointMse target of `v` at checkpoint 0 (t = 1) is inf"
        );
        assert!(CheckpointMse::new(&names, vec![], vec![]).is_err());
        assert!(CheckpointMse::new(&[], vec![1.0], vec![vec![]]).is_err());
        let ok = CheckpointMse::new(&names, vec![1.0], vec![row(0.0)]).unwrap();
        assert_eq!(
            message(ok.clone().weighted(&[1.0])),
            "invalid loss: CheckpointMse has 2 variables (x, v) but 1 weights were given"
        );
        assert_eq!(
            message(ok.weighted(&[1.0, -2.0])),
            "invalid loss: CheckpointMse weight of `v` is -2; it must be finite and not negative"
        );
    }

    #[test]
    fn a_prefix_of_the_checkpoints_is_never_out_of_range() {
        // Before the fields were private, `first` on a loss built with
        // fewer target rows than times (or no times) panicked in a slice
        // or in `clamp(1, 0)`; `new` refuses such a loss now.
        let loss = CheckpointMse::new(&["x"], vec![0.5, 1.0], vec![vec![1.0], vec![2.0]]).unwrap();
        for n in [0, 1, 2, 7] {
            let first = loss.first(n);
            assert_eq!(first.times().len(), n.clamp(1, 2));
            assert_eq!(first.targets().len(), first.times().len());
        }
    }

    #[test]
    fn a_bound_loss_reads_its_states_by_name_with_weights() {
        let opts = Options::default().rtol(1e-10).saveat(vec![0.5, 1.0]);
        let traj = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 1.0, &opts).unwrap();
        let targets = vec![vec![0.5, 0.0], vec![0.0, 0.25]];
        let unbound = CheckpointMse::new(&["v", "x"], vec![0.5, 1.0], targets)
            .unwrap()
            .weighted(&[2.0, 1.0])
            .unwrap();
        assert_eq!(
            unbound.eval(&traj).unwrap_err().to_string(),
            "invalid loss: CheckpointMse over v, x is not bound to a model; evaluate it \
             through Simulation::problem (or call Loss::bind first)"
        );
        let loss = unbound.bind(&context(0.0, 1.0)).unwrap().unwrap();
        let (x, v) = (|t: f64| t.cos(), |t: f64| -t.sin());
        let expected = (2.0 * (v(0.5) - 0.5).powi(2)
            + (x(0.5) - 0.0).powi(2)
            + 2.0 * (v(1.0) - 0.0).powi(2)
            + (x(1.0) - 0.25).powi(2))
            / 4.0;
        assert!((loss.eval(&traj).unwrap() - expected).abs() < 1e-8);
        let d_max = [v(0.5) - 0.5, x(0.5), v(1.0), x(1.0) - 0.25]
            .iter()
            .fold(0.0f64, |m, d| m.max(d.abs()));
        assert!((loss.max_deviation(&traj).unwrap() - d_max).abs() < 1e-8);
        // A checkpoint that is not a save time of the trajectory.
        let off = CheckpointMse::new(&["x"], vec![0.75], vec![vec![0.0]])
            .unwrap()
            .bind(&context(0.0, 1.0))
            .unwrap()
            .unwrap();
        assert_eq!(
            off.eval(&traj).unwrap_err(),
            SimError::Loss(LossError::NotASaveTime { t: 0.75 })
        );
        assert_eq!(
            off.eval(&traj).unwrap_err().to_string(),
            "invalid loss: CheckpointMse checkpoint t = 0.75 is not a save time of the trajectory \
             (solve with saveat at the checkpoints)"
        );
        let last = FinalValue::new("v")
            .bind(&context(0.0, 1.0))
            .unwrap()
            .unwrap();
        assert_eq!(last.eval(&traj).unwrap(), traj.final_state()[1]);
        assert_eq!(
            FinalValue::new("w").bind(&context(0.0, 1.0)).unwrap_err(),
            SimError::UnknownName {
                kind: "state",
                name: "w".into(),
                valid: vec!["x", "v"]
            }
        );
    }
}
