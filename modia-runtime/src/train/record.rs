//! The record of a training run (serde JSON): the settings, the seed, the
//! figures and wall time of every stage, and the trained values by name,
//! from which the run can be reproduced and its result loaded.

use crate::files::FileError;
use std::path::Path;

/// A stage of a run that ended: reached its threshold, or (the last one)
/// its budget.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StageRecord {
    /// Samples per experiment in its horizon (`None`: all of them).
    pub horizon: Option<usize>,
    /// Optimiser steps it took.
    pub iterations: usize,
    /// The loss when it ended.
    pub loss: f64,
    /// `d_max` when it ended.
    pub d_max: f64,
    /// Its wall time in seconds.
    pub seconds: f64,
}

/// What a run did, to reproduce it and to load its result.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainingRecord {
    /// `Model::NAME`.
    pub model: String,
    /// The settings of the run ([`super::Settings`]) as JSON.
    pub settings: serde_json::Value,
    /// `Optimizer::name`, and its state at the end.
    pub optimizer: String,
    /// The dataset's fingerprint ([`super::Dataset::fingerprint`]).
    pub dataset: u64,
    /// The experiments' names.
    pub experiments: Vec<String>,
    /// The stages, in order.
    pub stages: Vec<StageRecord>,
    /// Optimiser steps in all.
    pub iterations: usize,
    /// Whether the run reached its goal (every stage's threshold, or the
    /// gradient tolerance).
    pub finished: bool,
    /// Wall time of the training in seconds, resumed sessions included.
    pub seconds: f64,
    /// The trained entries by name with their final values.
    pub trained: Vec<(String, f64)>,
}

impl TrainingRecord {
    /// Writes the record as pretty JSON to `path`, atomically.
    pub fn write(&self, path: &Path) -> Result<(), FileError> {
        crate::files::write_atomic(path, |out| {
            serde_json::to_writer_pretty(&mut *out, self).map_err(std::io::Error::other)
        })
    }
}
