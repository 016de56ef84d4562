//! Errors of a problem's setup ([`SetupError`]): vectors, slot
//! implementations, weights, clocks and saved parameters that do not fit
//! the model they are given to.

use super::num;
use crate::Model;
use std::fmt;

/// Something given to a model (a vector, slot implementations, weights,
/// saved parameters) that does not fit it.
#[derive(Debug, Clone, PartialEq)]
pub enum SetupError {
    /// A vector of one entry per state has another length.
    StateLength {
        /// What the vector is: `the initial state`, `the initial values`,
        /// `the point of the Jacobian`.
        what: &'static str,
        /// [`crate::Model::NAME`].
        model: &'static str,
        /// The number of entries given.
        given: usize,
        /// The model's states.
        states: &'static [&'static str],
    },
    /// The parameter vector is shorter than the model's parameters.
    ParameterLength {
        /// [`crate::Model::NAME`].
        model: &'static str,
        /// The number of entries given.
        given: usize,
        /// The number of the model's parameters.
        parameters: usize,
    },
    /// The slot weights given have another length than the slots'.
    WeightCount {
        /// [`crate::Model::NAME`].
        model: &'static str,
        /// The number of the slots' weights.
        expected: usize,
        /// The number given.
        given: usize,
    },
    /// Another number of slot implementations than the model has slots.
    SlotCount {
        /// The model's slots.
        expected: usize,
        /// The implementations given.
        given: usize,
    },
    /// A slot implementation with other inputs or outputs than its slot.
    SlotShape {
        /// The slot.
        slot: &'static str,
        /// The slot's inputs, as the model names them.
        inputs: &'static [&'static str],
        /// The slot's outputs, as the model names them.
        outputs: &'static [&'static str],
        /// The implementation's number of inputs.
        given_inputs: usize,
        /// The implementation's number of outputs.
        given_outputs: usize,
    },
    /// An input map was set for a slot whose network has none (or for
    /// another number of inputs).
    NoInputMap {
        /// The slot.
        slot: String,
        /// The number of inputs of the map given.
        inputs: usize,
    },
    /// A sampled clock of the model has a start or interval (computed from
    /// its parameters) that cannot tick.
    Clock {
        /// The clock as written in the model.
        clock: &'static str,
        /// Its start time.
        start: f64,
        /// Its interval.
        interval: f64,
    },
    /// Saved parameters come from another model.
    SavedModel {
        /// The model they were saved from.
        saved: String,
        /// The model they are loaded into.
        model: &'static str,
    },
    /// Saved parameters have another number of entries than the model
    /// with its slots.
    SavedLength {
        /// [`crate::Model::NAME`].
        model: &'static str,
        /// The saved entries.
        given: usize,
        /// The model's physical parameters.
        parameters: usize,
        /// The slots' weights.
        weights: usize,
    },
    /// A saved entry has another name than the model's entry there.
    SavedName {
        /// The entry.
        index: usize,
        /// The saved name.
        saved: String,
        /// The model's name.
        model: String,
    },
    /// The model's structure changed since the parameters were saved.
    SavedStructure {
        /// [`crate::Model::NAME`].
        model: &'static str,
    },
    /// Text that is not a saved parameter file.
    NotSavedParameters {
        /// What the JSON reader reported.
        reason: String,
    },
}

/// Checks that `given` entries, of `what`, are one per state of `M`.
pub(crate) fn check_states<M: Model>(what: &'static str, given: usize) -> Result<(), SetupError> {
    if given == M::STATES.len() {
        Ok(())
    } else {
        Err(SetupError::StateLength {
            what,
            model: M::NAME,
            given,
            states: M::STATES,
        })
    }
}

/// Checks that a parameter vector of `given` entries holds at least the
/// parameters of `M` (slot weights follow them).
pub(crate) fn check_parameters<M: Model>(given: usize) -> Result<(), SetupError> {
    if given >= M::PARAMETERS.len() {
        Ok(())
    } else {
        Err(SetupError::ParameterLength {
            model: M::NAME,
            given,
            parameters: M::PARAMETERS.len(),
        })
    }
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetupError::StateLength {
                what,
                model,
                given,
                states,
            } => write!(
                f,
                "{what} has {given} entries; model {model} has {} states ({})",
                states.len(),
                states.join(", ")
            ),
            SetupError::ParameterLength {
                model,
                given,
                parameters,
            } => write!(
                f,
                "the parameter vector has {given} entries; model {model} has {parameters} parameters"
            ),
            SetupError::WeightCount {
                model,
                expected,
                given,
            } => write!(
                f,
                "the slots of {model} have {expected} weights, but {given} were given"
            ),
            SetupError::SlotCount { expected, given } => write!(
                f,
                "the model has {expected} slots, but {given} slot implementations were given"
            ),
            SetupError::SlotShape {
                slot,
                inputs,
                outputs,
                given_inputs,
                given_outputs,
            } => write!(
                f,
                "slot `{slot}` takes {} inputs ({}) and gives {} outputs ({}), but its \
                 implementation has {given_inputs} inputs and {given_outputs} outputs",
                inputs.len(),
                inputs.join(", "),
                outputs.len(),
                outputs.join(", ")
            ),
            SetupError::NoInputMap { slot, inputs } => write!(
                f,
                "slot `{slot}` has no input map for {inputs} inputs (wrap its network in ann::Prescaled)"
            ),
            SetupError::Clock {
                clock,
                start,
                interval,
            } => write!(
                f,
                "the clock `{clock}` needs a finite start and a positive interval, but has start {} and interval {}",
                num(*start),
                num(*interval)
            ),
            SetupError::SavedModel { saved, model } => write!(
                f,
                "the parameters were saved from model `{saved}`, not `{model}`"
            ),
            SetupError::SavedLength {
                model,
                given,
                parameters,
                weights,
            } => write!(
                f,
                "the saved vector has {given} entries, but {model} with these slots has {} \
                 ({parameters} physical parameters and {weights} slot weights)",
                parameters + weights
            ),
            SetupError::SavedName {
                index,
                saved,
                model,
            } => write!(
                f,
                "entry {index} of the saved vector is `{saved}`, but the model's is `{model}`"
            ),
            SetupError::SavedStructure { model } => write!(
                f,
                "the structure of `{model}` changed since the parameters were saved \
                 (equations, states or slots differ)"
            ),
            SetupError::NotSavedParameters { reason } => {
                write!(f, "not a saved parameter file: {reason}")
            }
        }
    }
}

impl std::error::Error for SetupError {}
