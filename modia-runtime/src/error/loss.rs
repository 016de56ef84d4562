//! Errors of a loss ([`LossError`]): its construction (checkpoints,
//! targets, weights), its binding to a model and a span, and its
//! evaluation on a trajectory.

use super::num;
use std::fmt;

/// A loss that cannot be built, bound or evaluated.
#[derive(Debug, Clone, PartialEq)]
pub enum LossError {
    /// A checkpoint loss without checkpoints or without variables.
    Empty,
    /// Another number of target rows than checkpoints.
    TargetRows {
        /// The rows given.
        rows: usize,
        /// The checkpoints.
        checkpoints: usize,
    },
    /// A row of targets with another length than the variables.
    TargetRowLength {
        /// The row (checkpoint index).
        row: usize,
        /// Its entries.
        given: usize,
        /// The compared variables.
        names: Vec<String>,
    },
    /// A checkpoint time is NaN or infinite.
    CheckpointNotFinite {
        /// The checkpoint index.
        index: usize,
        /// Its time.
        t: f64,
    },
    /// Checkpoint times that do not increase strictly.
    CheckpointsNotIncreasing {
        /// The first checkpoint not after its predecessor.
        index: usize,
        /// Its time.
        t: f64,
        /// The time of its predecessor.
        previous: f64,
    },
    /// A target is NaN or infinite.
    TargetNotFinite {
        /// The variable.
        variable: String,
        /// The checkpoint index.
        checkpoint: usize,
        /// The checkpoint's time.
        t: f64,
        /// The target.
        value: f64,
    },
    /// Every target is missing.
    NoTargets {
        /// The compared variables.
        names: Vec<String>,
    },
    /// Another number of weights than variables.
    WeightCount {
        /// The compared variables.
        names: Vec<String>,
        /// The weights given.
        given: usize,
    },
    /// A weight that is negative, NaN or infinite.
    Weight {
        /// The variable.
        variable: String,
        /// The weight.
        value: f64,
    },
    /// A checkpoint outside the span of the solves.
    CheckpointOutsideSpan {
        /// The checkpoint index.
        index: usize,
        /// Its time.
        t: f64,
        /// Start of the span.
        t0: f64,
        /// End of the span.
        t1: f64,
    },
    /// A final value of an algebraic variable: a final value reads a state.
    AlgebraicFinalValue {
        /// The variable.
        name: String,
        /// [`crate::Model::NAME`].
        model: &'static str,
        /// The model's states.
        states: &'static [&'static str],
    },
    /// A loss evaluated before it was bound to a model.
    Unbound {
        /// The kind of loss (`CheckpointMse`).
        loss: &'static str,
        /// The variables it reads.
        names: Vec<String>,
    },
    /// A bound loss evaluated on a trajectory with fewer states than its
    /// model.
    StateIndex {
        /// The kind of loss.
        loss: &'static str,
        /// The variable read.
        variable: String,
        /// Its state index.
        index: usize,
        /// The trajectory's states.
        states: usize,
    },
    /// A loss of algebraic variables evaluated on a trajectory that does
    /// not hold them.
    ObservedMissing {
        /// The kind of loss.
        loss: &'static str,
    },
    /// A checkpoint that is not a save time of the trajectory evaluated.
    NotASaveTime {
        /// The checkpoint's time.
        t: f64,
    },
}

impl fmt::Display for LossError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LossError::Empty => {
                f.write_str("CheckpointMse needs at least one checkpoint and one variable")
            }
            LossError::TargetRows { rows, checkpoints } => write!(
                f,
                "CheckpointMse has {rows} rows of targets for {checkpoints} checkpoints"
            ),
            LossError::TargetRowLength { row, given, names } => write!(
                f,
                "CheckpointMse target row {row} has {given} entries for {} variables ({})",
                names.len(),
                names.join(", ")
            ),
            LossError::CheckpointNotFinite { index, t } => {
                write!(f, "CheckpointMse checkpoint time {index} is {}", num(*t))
            }
            LossError::CheckpointsNotIncreasing { index, t, previous } => write!(
                f,
                "CheckpointMse checkpoint times must increase: time {index} is {}, after {}",
                num(*t),
                num(*previous)
            ),
            LossError::TargetNotFinite {
                variable,
                checkpoint,
                t,
                value,
            } => write!(
                f,
                "CheckpointMse target of `{variable}` at checkpoint {checkpoint} (t = {}) is {}",
                num(*t),
                num(*value)
            ),
            LossError::NoTargets { names } => write!(
                f,
                "CheckpointMse has no target present (every sample of {} is missing)",
                names.join(", ")
            ),
            LossError::WeightCount { names, given } => write!(
                f,
                "CheckpointMse has {} variables ({}) but {given} weights were given",
                names.len(),
                names.join(", ")
            ),
            LossError::Weight { variable, value } => write!(
                f,
                "CheckpointMse weight of `{variable}` is {}; it must be finite and not negative",
                num(*value)
            ),
            LossError::CheckpointOutsideSpan { index, t, t0, t1 } => write!(
                f,
                "CheckpointMse checkpoint {index} (t = {}) is outside the span [{}, {}]",
                num(*t),
                num(*t0),
                num(*t1)
            ),
            LossError::AlgebraicFinalValue {
                name,
                model,
                states,
            } => write!(
                f,
                "`{name}` is an algebraic variable of model {model}; a final value reads a state \
                 ({}): compare {name} in a CheckpointMse at the end of the span",
                states.join(", ")
            ),
            LossError::Unbound { loss, names } => write!(
                f,
                "{loss} over {} is not bound to a model; evaluate it through \
                 Simulation::problem (or call Loss::bind first)",
                names.join(", ")
            ),
            LossError::StateIndex {
                loss,
                variable,
                index,
                states,
            } => write!(
                f,
                "{loss} reads `{variable}` (state index {index}), but the trajectory has {states} states"
            ),
            LossError::ObservedMissing { loss } => write!(
                f,
                "{loss} reads algebraic variables that the trajectory does not hold; \
                 evaluate it through Simulation::problem, which observes them"
            ),
            LossError::NotASaveTime { t } => write!(
                f,
                "CheckpointMse checkpoint t = {} is not a save time of the trajectory \
                 (solve with saveat at the checkpoints)",
                num(*t)
            ),
        }
    }
}

impl std::error::Error for LossError {}
