//! The whole state of a training run in one JSON file, written
//! atomically ([`crate::files::write_atomic`]: temporary file, fsync,
//! rename) after every stage and every few iterations, so that an
//! interrupted run resumes to the bit-identical result of an uninterrupted
//! one: the optimiser's variables and internal state, the horizon, the
//! iteration counters and the stages so far, with what identifies the run
//! (model, trained parameters, dataset fingerprint, settings), so that a
//! checkpoint of another run is refused.

use super::TrainError;
use super::record::StageRecord;
use std::path::Path;

/// What a checkpoint file starts with; a file without it is not one.
const FORMAT: &str = "modia-rs training checkpoint 1";

/// What identifies a run: a checkpoint resumes only the run it was written by.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Identity {
    /// `Model::NAME`.
    pub(crate) model: String,
    /// Names of the trained entries of the flat parameter vector.
    pub(crate) trained: Vec<String>,
    /// `Dataset::fingerprint`.
    pub(crate) dataset: u64,
    /// The settings, as JSON (schedule, fit, method, shooting, ...).
    pub(crate) settings: serde_json::Value,
    /// `Optimizer::name`.
    pub(crate) optimizer: String,
}

/// The state of a run between two iterations.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct State {
    /// The optimiser's variables (unconstrained, see `Bounds`).
    pub(crate) variables: Vec<f64>,
    /// `Optimizer::state`.
    pub(crate) optimizer: serde_json::Value,
    /// Samples per experiment in the current stage (`None`: all).
    pub(crate) horizon: Option<usize>,
    /// Optimiser steps taken so far.
    pub(crate) iteration: usize,
    /// Steps in the current stage.
    pub(crate) stage_iterations: usize,
    /// The stages finished so far.
    pub(crate) stages: Vec<StageRecord>,
    /// Training wall time so far, in seconds (earlier sessions included).
    pub(crate) seconds: f64,
    /// Whether the run had ended, and if so whether it reached its goal.
    pub(crate) ended: Option<bool>,
    /// Entries of the parameter vector that the run set, not trained (a
    /// refitted input map), by index.
    pub(crate) fixed: Vec<(usize, f64)>,
}

#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    identity: Identity,
    state: State,
}

/// Writes `state` of the run `identity` to `path`, atomically.
pub(crate) fn write(path: &Path, identity: &Identity, state: &State) -> Result<(), TrainError> {
    let file = File {
        format: FORMAT.into(),
        identity: identity.clone(),
        state: state.clone(),
    };
    crate::files::write_atomic(path, |out| {
        serde_json::to_writer(&mut *out, &file).map_err(std::io::Error::other)
    })
    .map_err(TrainError::File)
}

/// Reads the state of the run `identity` from `path`; `Ok(None)` if there
/// is no such file. A file that is not a checkpoint, is truncated, or was
/// written by another run (model, trained parameters, dataset, settings or
/// optimiser) is an error naming the file and the difference.
pub(crate) fn read(path: &Path, identity: &Identity) -> Result<Option<State>, TrainError> {
    let bad = |message: String| TrainError::Checkpoint {
        path: path.to_owned(),
        message,
    };
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(bad(format!("cannot be read: {e}"))),
    };
    let file: File = serde_json::from_str(&text).map_err(|e| {
        bad(format!(
            "is not a complete training checkpoint ({e}); delete it to start afresh"
        ))
    })?;
    if file.format != FORMAT {
        return Err(bad(format!("has format `{}`, not `{FORMAT}`", file.format)));
    }
    let (theirs, ours) = (&file.identity, identity);
    let differs = |what: &str, a: String, b: String| {
        Err(bad(format!(
            "was written by another run: its {what} is {a}, this run's is {b}; \
             use another checkpoint file or delete it to start afresh"
        )))
    };
    if theirs.model != ours.model {
        return differs("model", theirs.model.clone(), ours.model.clone());
    }
    if theirs.trained != ours.trained {
        return differs(
            "trained parameters",
            describe(&theirs.trained),
            describe(&ours.trained),
        );
    }
    if theirs.dataset != ours.dataset {
        return differs(
            "dataset (fingerprint)",
            format!("{:016x}", theirs.dataset),
            format!("{:016x}", ours.dataset),
        );
    }
    if theirs.optimizer != ours.optimizer {
        return differs(
            "optimiser",
            theirs.optimizer.clone(),
            ours.optimizer.clone(),
        );
    }
    if theirs.settings != ours.settings {
        return differs(
            "settings",
            theirs.settings.to_string(),
            ours.settings.to_string(),
        );
    }
    Ok(Some(file.state))
}

/// A list of names for a message: the first few and how many.
fn describe(names: &[String]) -> String {
    match names.len() {
        0..=4 => names.join(", "),
        n => format!("{}, ... ({n} in all)", names[..3].join(", ")),
    }
}
