//! Errors of the solver options and the span ([`OptionsError`]), found when
//! a solve plans its steps, before any evaluation of the model.

use super::num;
use std::fmt;

/// An option, the span or a save or stop time that a solve cannot use.
#[derive(Debug, Clone, PartialEq)]
pub enum OptionsError {
    /// The span `[t0, t1]` has a NaN or infinite end.
    SpanNotFinite {
        /// Start of the span.
        t0: f64,
        /// End of the span.
        t1: f64,
    },
    /// The span does not have `t1 > t0`.
    SpanNotIncreasing {
        /// Start of the span.
        t0: f64,
        /// End of the span.
        t1: f64,
    },
    /// An option that must be positive and finite is not (`rtol`,
    /// `initial_step`, `max_step`, `saveat_every`, the RK4 step `dt`).
    NotPositive {
        /// The option, as its builder method names it.
        option: &'static str,
        /// The value given.
        value: f64,
    },
    /// The absolute tolerance of a state is not positive and finite.
    AtolNotPositive {
        /// The state (from [`crate::Model::STATES`]).
        state: &'static str,
        /// The tolerance given.
        value: f64,
    },
    /// Per-state absolute tolerances ([`crate::Tolerance::PerState`]) of
    /// another length than the model's states.
    AtolLength {
        /// The number of tolerances given.
        given: usize,
        /// The model's states ([`crate::Model::STATES`]).
        states: &'static [&'static str],
    },
    /// A count that must be at least 1 is 0 (`max_steps`,
    /// `adjoint_stored_steps`).
    Zero {
        /// The option.
        option: &'static str,
    },
    /// `adaptive(false)` without `initial_step(h)`: a fixed-step run of an
    /// adaptive method needs its step size.
    FixedStepWithoutStep,
    /// A save or stop time is NaN or infinite.
    TimeNotFinite {
        /// `saveat` or `tstops`.
        option: &'static str,
        /// The time given.
        t: f64,
    },
    /// A save time is outside the span.
    TimeOutsideSpan {
        /// `saveat`.
        option: &'static str,
        /// The time given.
        t: f64,
        /// Start of the span.
        t0: f64,
        /// End of the span.
        t1: f64,
    },
    /// `saveat_every(dt)` asks for more save points than a solve keeps.
    TooManySavePoints {
        /// The interval given.
        every: f64,
        /// The number of save points it asks for.
        points: f64,
    },
    /// A solution was asked for a time between its save points, but it was
    /// solved with `Options::dense(false)`.
    NoDenseOutput,
}

/// Checks that `[t0, t1]` is a span a solve can run over: finite, `t1 > t0`.
pub(crate) fn check_span(t0: f64, t1: f64) -> Result<(), OptionsError> {
    if !(t0.is_finite() && t1.is_finite()) {
        Err(OptionsError::SpanNotFinite { t0, t1 })
    } else if t1 <= t0 {
        Err(OptionsError::SpanNotIncreasing { t0, t1 })
    } else {
        Ok(())
    }
}

impl fmt::Display for OptionsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptionsError::SpanNotFinite { t0, t1 } => {
                write!(f, "the span [{}, {}] must be finite", num(*t0), num(*t1))
            }
            OptionsError::SpanNotIncreasing { t0, t1 } => write!(
                f,
                "the span must have t1 > t0, got t0 = {}, t1 = {}",
                num(*t0),
                num(*t1)
            ),
            OptionsError::NotPositive { option, value } => {
                write!(
                    f,
                    "{option} must be positive and finite, got {}",
                    num(*value)
                )
            }
            OptionsError::AtolNotPositive { state, value } => write!(
                f,
                "atol of state `{state}` must be positive and finite, got {}",
                num(*value)
            ),
            OptionsError::AtolLength { given, states } => write!(
                f,
                "{given} absolute tolerances were given for the {} states ({}); set them with \
                 Options::atol_by_name",
                states.len(),
                states.join(", ")
            ),
            OptionsError::Zero { option } => write!(f, "{option} must be at least 1"),
            OptionsError::FixedStepWithoutStep => {
                f.write_str("adaptive(false) needs initial_step(h), the constant step size")
            }
            OptionsError::TimeNotFinite { option, t } => {
                write!(f, "{option} time {} is not finite", num(*t))
            }
            OptionsError::TimeOutsideSpan { option, t, t0, t1 } => write!(
                f,
                "{option} time {} is outside the span [{}, {}]",
                num(*t),
                num(*t0),
                num(*t1)
            ),
            OptionsError::TooManySavePoints { every, points } => write!(
                f,
                "saveat_every({}) asks for {} save points",
                num(*every),
                num(*points)
            ),
            OptionsError::NoDenseOutput => f.write_str(
                "this solution has no dense output (it was solved with Options::dense(false))",
            ),
        }
    }
}

impl std::error::Error for OptionsError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_are_checked_for_finiteness_then_order() {
        assert_eq!(check_span(0.0, 1.0), Ok(()));
        assert_eq!(
            check_span(0.0, f64::NAN).unwrap_err().to_string(),
            "the span [0, NaN] must be finite"
        );
        assert_eq!(
            check_span(1.0, 1.0),
            Err(OptionsError::SpanNotIncreasing { t0: 1.0, t1: 1.0 })
        );
        assert_eq!(
            OptionsError::AtolNotPositive {
                state: "v",
                value: -1e-9
            }
            .to_string(),
            "atol of state `v` must be positive and finite, got -1e-9"
        );
    }
}
