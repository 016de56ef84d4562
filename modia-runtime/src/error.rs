//! Errors of a simulation, returned as values.
//!
//! Nothing in the solvers panics on a bad run: a model that produces NaN, a
//! step size that collapses, a typo in a parameter name or an inconsistent
//! option all come back as a [`SimError`] that says what went wrong, where
//! (the time) and, where it applies, which variable.

use crate::ModelError;
use std::fmt;

/// Why a simulation (or a look-up in its result) failed.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// The derivative of a state (or a state itself) became NaN or infinite,
    /// in its value or in one of its derivative parts, and no smaller step
    /// avoided it.
    NonFinite {
        /// Time of the evaluation that produced the non-finite number.
        t: f64,
        /// The state whose derivative was non-finite (from [`crate::Model::STATES`]).
        variable: &'static str,
    },
    /// The step-size controller asked for a step too small to advance time
    /// (the problem is probably stiff or singular there).
    StepSizeUnderflow {
        /// Time at which the step could not be taken.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The step budget ([`crate::Options::max_steps`]) ran out before the end
    /// of the span.
    MaxSteps {
        /// Time reached.
        t: f64,
        /// Steps attempted (accepted and rejected).
        steps: usize,
    },
    /// The options (or the span, or the initial state) are inconsistent; the
    /// message names the problem.
    InvalidOptions(String),
    /// The slot implementations do not fit the model's slots (count, inputs
    /// or outputs), or saved parameters do not fit the model; the message
    /// says what differs.
    Mismatch(String),
    /// A name given by the user is not a parameter, state or variable of the
    /// model.
    UnknownName {
        /// What kind of name was expected: `"parameter"`, `"state"` or `"variable"`.
        kind: &'static str,
        /// The name as given.
        name: String,
        /// Every valid name of that kind.
        valid: Vec<&'static str>,
    },
    /// A time outside the solved span was asked of a solution.
    OutOfSpan {
        /// The time asked for.
        t: f64,
        /// Start of the solved span.
        t0: f64,
        /// End of the solved span.
        t1: f64,
    },
    /// The model's equations failed at time `t` (for example an algebraic loop
    /// that did not converge) and no smaller step avoided it.
    Model {
        /// Time of the failed evaluation.
        t: f64,
        /// What the model reported.
        source: ModelError,
    },
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::NonFinite { t, variable } => {
                write!(
                    f,
                    "the derivative of state `{variable}` is not finite (NaN or infinite) at t = {t}"
                )
            }
            SimError::StepSizeUnderflow { t, h } => {
                write!(
                    f,
                    "step size underflow at t = {t}: h = {h:e} is too small to advance time"
                )
            }
            SimError::MaxSteps { t, steps } => {
                write!(
                    f,
                    "gave up after {steps} steps at t = {t} (raise Options::max_steps)"
                )
            }
            SimError::InvalidOptions(message) => write!(f, "invalid options: {message}"),
            SimError::Mismatch(message) => f.write_str(message),
            SimError::UnknownName { kind, name, valid } => {
                write!(f, "unknown {kind} `{name}`; valid {kind} names: ")?;
                if valid.is_empty() {
                    f.write_str("(none)")
                } else {
                    f.write_str(&valid.join(", "))
                }
            }
            SimError::OutOfSpan { t, t0, t1 } => {
                write!(f, "time {t} is outside the solved span [{t0}, {t1}]")
            }
            SimError::Model { t, source } => {
                write!(f, "model evaluation failed at t = {t}: {source}")
            }
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Model { source, .. } => Some(source),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_the_problem() {
        let e = SimError::UnknownName {
            kind: "parameter",
            name: "Tx".into(),
            valid: vec!["T", "k"],
        };
        assert_eq!(
            e.to_string(),
            "unknown parameter `Tx`; valid parameter names: T, k"
        );
        let e = SimError::NonFinite {
            t: 0.5,
            variable: "v",
        };
        assert_eq!(
            e.to_string(),
            "the derivative of state `v` is not finite (NaN or infinite) at t = 0.5"
        );
        let e = SimError::Model {
            t: 1.0,
            source: ModelError::Evaluation {
                message: "bad".into(),
            },
        };
        assert_eq!(e.to_string(), "model evaluation failed at t = 1: bad");
        assert!(std::error::Error::source(&e).is_some());
        assert_eq!(
            SimError::InvalidOptions("rtol".into()).to_string(),
            "invalid options: rtol"
        );
    }
}
