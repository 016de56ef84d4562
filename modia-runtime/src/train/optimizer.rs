//! The [`Optimizer`] trait that a trainer drives, whatever the method
//! ([`super::Adam`], [`super::Lbfgs`] or the user's own), and the errors
//! all optimisers share.

use super::Bound;
use crate::error::num;
use std::fmt;

/// The objective as [`Optimizer::step`] sees it: its value and gradient at
/// a point, or why it could not be evaluated there.
pub type Evaluate<'a, E> = dyn FnMut(&[f64]) -> Result<(f64, Vec<f64>), E> + 'a;

/// An optimiser that a trainer can drive step by step, checkpoint and
/// resume.
///
/// A trainer generic over `O: Optimizer` calls [`check_settings`] once,
/// then [`step`] with the objective's value and gradient at the current
/// parameters until it has enough or the optimiser reports
/// [`StepOutcome::Converged`]; [`state`] and [`restore`] save and resume the
/// optimiser with the parameters.
///
/// [`check_settings`]: Optimizer::check_settings
/// [`step`]: Optimizer::step
/// [`state`]: Optimizer::state
/// [`restore`]: Optimizer::restore
pub trait Optimizer {
    /// Name in records and checkpoints (`"Adam"`, `"L-BFGS"`).
    fn name(&self) -> &'static str;

    /// Whether the settings are in range; called before the first step.
    /// The message names the setting and its value.
    fn check_settings(&self) -> Result<(), OptimizerError>;

    /// One iteration from `x` (changed in place), given the objective's
    /// `value` and `gradient` at `x`. The optimiser may call `evaluate` at
    /// other points (a line search), which returns the objective's value
    /// and gradient there.
    ///
    /// On an error, `x` and the optimiser's state are unchanged.
    fn step<E>(
        &mut self,
        x: &mut [f64],
        value: f64,
        gradient: &[f64],
        evaluate: &mut Evaluate<'_, E>,
    ) -> Result<StepOutcome, StepError<E>>;

    /// The whole internal state (moments, step count, L-BFGS history, …)
    /// for a checkpoint, as JSON. The settings are not part of it: an
    /// optimiser built with the same settings and [`restore`]d from it
    /// continues bit-identically.
    ///
    /// [`restore`]: Optimizer::restore
    fn state(&self) -> serde_json::Value;

    /// Takes up a state from [`state`]; a state of another optimiser, or
    /// one that does not fit these settings, is refused as
    /// [`OptimizerError::State`] and changes nothing.
    ///
    /// [`state`]: Optimizer::state
    fn restore(&mut self, state: &serde_json::Value) -> Result<(), OptimizerError>;
}

/// What a successful [`Optimizer::step`] achieved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepOutcome {
    /// The parameters moved; more steps may improve them.
    Moved,
    /// No further progress is possible (the gradient is below the
    /// tolerance, the decrease below its tolerance, or the line search
    /// found no decrease); `x` holds the best point reached.
    Converged,
}

/// Why an [`Optimizer::step`] failed; `x` and the optimiser are unchanged.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError<E> {
    /// The optimiser refused the step.
    Optimizer(OptimizerError),
    /// The objective failed at a point the optimiser asked for.
    Objective(E),
}

impl<E: fmt::Display> fmt::Display for StepError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::Optimizer(e) => e.fmt(f),
            StepError::Objective(e) => write!(f, "the objective failed: {e}"),
        }
    }
}

impl<E: std::error::Error + 'static> std::error::Error for StepError<E> {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            StepError::Optimizer(e) => Some(e),
            StepError::Objective(e) => Some(e),
        }
    }
}

/// Why an optimiser, or the [`super::Bounds`] of its parameters, refused.
#[derive(Debug, Clone, PartialEq)]
pub enum OptimizerError {
    /// A setting is out of its range.
    Settings {
        /// [`Optimizer::name`].
        optimizer: &'static str,
        /// Which setting, its value and its range.
        message: String,
    },
    /// The parameters, or the gradient, differ in length from what the
    /// step expects (the earlier steps, a restored state, the parameters).
    Lengths {
        /// [`Optimizer::name`].
        optimizer: &'static str,
        /// The step that was refused (1 for the first).
        step: usize,
        /// Number of parameters of the earlier steps or the restored state
        /// (that of `x` at the first step).
        expected: usize,
        /// Number of parameters given.
        parameters: usize,
        /// Number of gradient entries given.
        gradient: usize,
    },
    /// A parameter, a gradient entry or the objective's value is NaN or
    /// infinite.
    NonFinite {
        /// [`Optimizer::name`].
        optimizer: &'static str,
        /// The step that was refused.
        step: usize,
        /// `"parameter"`, `"gradient entry"`, `"objective value"`, or the
        /// last two at a trial point of a line search.
        what: &'static str,
        /// The entry's index, for vectors.
        index: Option<usize>,
        /// The value.
        value: f64,
    },
    /// A checkpoint state that does not fit: of another optimiser, not of
    /// the form [`Optimizer::state`] writes, or of other settings.
    State {
        /// [`Optimizer::name`] of the optimiser that refused it.
        optimizer: &'static str,
        /// What does not fit.
        message: String,
    },
    /// The underlying solver failed in a way none of the others describe.
    Solver {
        /// [`Optimizer::name`].
        optimizer: &'static str,
        /// The step that was refused.
        step: usize,
        /// The solver's message.
        message: String,
    },
    /// A [`Bound`] with limits that are not finite, or a lower limit not
    /// below the upper.
    InvalidBound {
        /// Index of the parameter.
        index: usize,
        /// The bound.
        bound: Bound,
    },
    /// A parameter not strictly inside its [`Bound`] (or not finite).
    OutOfBounds {
        /// Index of the parameter.
        index: usize,
        /// Its value.
        value: f64,
        /// Its bound.
        bound: Bound,
    },
    /// Parameters and bounds differ in number.
    BoundsLength {
        /// Number of bounds.
        bounds: usize,
        /// Number of parameters given.
        parameters: usize,
    },
}

impl fmt::Display for OptimizerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptimizerError::Settings { optimizer, message } => write!(f, "{optimizer}: {message}"),
            OptimizerError::Lengths {
                optimizer,
                step,
                expected,
                parameters,
                gradient,
            } => {
                write!(f, "{optimizer} step {step}: ")?;
                if parameters == expected {
                    write!(f, "{gradient} gradient entries for {parameters} parameters")
                } else {
                    write!(
                        f,
                        "{parameters} parameters, but the earlier steps had {expected}"
                    )
                }
            }
            OptimizerError::NonFinite {
                optimizer,
                step,
                what,
                index,
                value,
            } => {
                write!(f, "{optimizer} step {step}: {what} ")?;
                if let Some(i) = index {
                    write!(f, "{i} ")?;
                }
                write!(f, "is {}; the parameters were not changed", num(*value))
            }
            OptimizerError::State { optimizer, message } => {
                write!(f, "cannot restore the {optimizer} state: {message}")
            }
            OptimizerError::Solver {
                optimizer,
                step,
                message,
            } => write!(
                f,
                "{optimizer} step {step}: {message}; the parameters were not changed"
            ),
            OptimizerError::InvalidBound { index, bound } => write!(
                f,
                "the bound of parameter {index} ({bound}) is invalid: limits must be finite, and the lower below the upper"
            ),
            OptimizerError::OutOfBounds {
                index,
                value,
                bound,
            } => write!(
                f,
                "parameter {index} is {}, not strictly inside its bound ({bound})",
                num(*value)
            ),
            OptimizerError::BoundsLength { bounds, parameters } => {
                write!(f, "{parameters} parameters for {bounds} bounds")
            }
        }
    }
}

impl std::error::Error for OptimizerError {}

/// The 2-norm of `v`, scaled by its largest entry so that the squares of
/// large finite entries do not overflow.
pub(super) fn norm2(v: &[f64]) -> f64 {
    let scale = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * v.iter().map(|x| (x / scale).powi(2)).sum::<f64>().sqrt()
}

/// The first entry of `values` that is not finite, as an
/// [`OptimizerError::NonFinite`] of `what` at `step`.
pub(super) fn check_finite(
    optimizer: &'static str,
    step: usize,
    what: &'static str,
    values: &[f64],
) -> Result<(), OptimizerError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(OptimizerError::NonFinite {
            optimizer,
            step,
            what,
            index: Some(i),
            value: values[i],
        }),
    }
}

/// `x` and `gradient` against the `expected` number of parameters, as an
/// [`OptimizerError::Lengths`] at `step`.
pub(super) fn check_lengths(
    optimizer: &'static str,
    step: usize,
    expected: usize,
    x: &[f64],
    gradient: &[f64],
) -> Result<(), OptimizerError> {
    if x.len() == expected && gradient.len() == expected {
        Ok(())
    } else {
        Err(OptimizerError::Lengths {
            optimizer,
            step,
            expected,
            parameters: x.len(),
            gradient: gradient.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_norm_of_large_entries_does_not_overflow() {
        assert_eq!(norm2(&[3.0, 4.0]), 5.0);
        assert!((norm2(&[3e200, -4e200]) / 5e200 - 1.0).abs() < 1e-15);
        assert_eq!(norm2(&[]), 0.0);
    }

    #[test]
    fn lengths_name_the_parameters_or_the_gradient() {
        let e = check_lengths("Adam", 3, 2, &[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "Adam step 3: 3 parameters, but the earlier steps had 2"
        );
        let e = check_lengths("L-BFGS", 1, 2, &[1.0, 2.0], &[1.0]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "L-BFGS step 1: 1 gradient entries for 2 parameters"
        );
    }

    #[test]
    fn step_errors_show_the_objectives_message() {
        let e: StepError<String> = StepError::Objective("the solver diverged".into());
        assert_eq!(e.to_string(), "the objective failed: the solver diverged");
    }
}
