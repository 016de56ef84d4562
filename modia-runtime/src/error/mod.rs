//! Errors of a simulation, returned as values.
//!
//! Nothing in the solvers panics on a bad run: a model that produces NaN, a
//! step size that collapses, a typo in a parameter name or an inconsistent
//! option all come back as a [`SimError`] that says what went wrong, where
//! (the time) and, where it applies, which variable.

mod loss;
mod options;
mod request;
mod setup;

pub use loss::LossError;
pub use options::OptionsError;
pub(crate) use options::check_span;
pub use request::RequestError;
pub use setup::SetupError;
pub(crate) use setup::{check_parameters, check_states};

use crate::ModelError;
use std::fmt;

/// A number as every message of the runtime prints it: plainly when its
/// magnitude is between `1e-4` and `1e6` (or zero), in scientific notation
/// (`1e-295`, `2.5e300`) otherwise, so that no time or value is spelled
/// with hundreds of digits.
pub fn num(x: f64) -> Num {
    Num(x)
}

/// A number to display (see [`num`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e6).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// Why a non-finite number is not finite, for a message: NaN comes from an
/// operation outside its domain, an infinity from a division by zero or an
/// overflow.
pub fn non_finite_cause(value: f64) -> &'static str {
    if value.is_nan() {
        "NaN: an operation outside its domain, such as sqrt or log of a negative number, 0/0 or inf - inf"
    } else {
        "infinite: a division by zero or an overflow"
    }
}

/// The index of `name` in `names` (a model's parameters, states, ...), or
/// [`SimError::UnknownName`] listing them as `kind` names.
pub(crate) fn lookup(
    kind: &'static str,
    names: &'static [&'static str],
    name: &str,
) -> Result<usize, SimError> {
    names
        .iter()
        .position(|n| *n == name)
        .ok_or_else(|| SimError::UnknownName {
            kind,
            name: name.to_string(),
            valid: names.to_vec(),
        })
}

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
        /// In a solve in dual numbers with [`crate::ErrorNorm::WithPartials`]:
        /// the derivative direction (index of the partials) whose error
        /// dominated the norm of the last rejected step, `None` when the
        /// values did. The sensitivity layer names it.
        partial: Option<usize>,
    },
    /// The step budget ([`crate::Options::max_steps`]) ran out before the end
    /// of the span.
    MaxSteps {
        /// Time reached.
        t: f64,
        /// Steps attempted (accepted and rejected).
        steps: usize,
        /// Whether the explicit method's steps were mostly limited by its
        /// stability rather than by its accuracy (Hairer's test
        /// `h·‖k₇ − k₆‖ / ‖Y₇ − Y₆‖` beyond Tsit5's stability boundary on
        /// more than half of the accepted steps): the problem is stiff, and
        /// [`crate::Solver::Rodas4`] takes far fewer steps. Always `false`
        /// for Rodas4 and fixed-step runs.
        stiff: bool,
    },
    /// A variable that is not a state (an algebraic variable the solver
    /// never needed) became NaN or infinite at a save point or at a time
    /// asked of a solution, while the states stayed finite.
    NonFiniteVariable {
        /// Time of the observation.
        t: f64,
        /// The variable (from [`crate::Model::VARIABLES`]).
        variable: &'static str,
        /// Its value there.
        value: f64,
    },
    /// An initial value or a parameter given to a solve is NaN or infinite.
    NonFiniteInput {
        /// `"initial value of state"` or `"parameter"`.
        kind: &'static str,
        /// The state or parameter (`parameter entry 12` for a slot weight).
        name: String,
        /// The value given.
        value: f64,
    },
    /// An option or the span cannot be used (see [`OptionsError`]).
    Options(OptionsError),
    /// Something given to the model does not fit it: a vector's length,
    /// slot implementations, saved parameters (see [`SetupError`]).
    Setup(SetupError),
    /// A loss cannot be built, bound or evaluated (see [`LossError`]).
    Loss(LossError),
    /// A sensitivity request cannot be run as asked (see [`RequestError`]).
    Request(RequestError),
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
    /// A relation switched again and again within a vanishing time: the
    /// model chatters there (Zeno behaviour: a bouncing ball coming to
    /// rest, Coulomb friction `sign(v)` at `v = 0` under a force smaller
    /// than the friction). Integrating on would take ever smaller steps or
    /// let the ball fall through the floor, so the solve stops.
    Chattering {
        /// Time of the last switch.
        t: f64,
        /// The relation as written in the model.
        relation: &'static str,
        /// How many times in a row it switched on within `within` of the last time.
        switches: usize,
        /// The interval (seconds of model time) below which switches count as chattering.
        within: f64,
    },
    /// The event iteration at one instant did not settle: relations or
    /// `when` clauses kept changing after
    /// [`crate::events::MAX_EVENT_PASSES`] passes.
    EventIteration {
        /// Time of the event.
        t: f64,
        /// The passes run: fewer than the bound where the iteration came
        /// back to a state it had left (it would cycle forever).
        passes: usize,
        /// The relations and `when` conditions that changed in the passes
        /// of the cycle, or in the last pass.
        conditions: Vec<&'static str>,
    },
    /// A relation reached zero without crossing it (its rate was zero at
    /// the located event), so the event time has no derivative with
    /// respect to the parameters: the sensitivities are undefined there.
    GrazingEvent {
        /// Time of the event.
        t: f64,
        /// The relation as written in the model.
        relation: &'static str,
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
                    "the derivative of state `{variable}` is not finite (NaN or infinite) at t = {}",
                    num(*t)
                )
            }
            SimError::StepSizeUnderflow { t, h, partial } => {
                write!(
                    f,
                    "step size underflow at t = {}: h = {h:e} is too small to advance time",
                    num(*t)
                )?;
                match partial {
                    Some(j) => write!(
                        f,
                        " (the error norm was dominated by derivative part {j}, a sensitivity, not by the values)"
                    ),
                    None => Ok(()),
                }
            }
            SimError::MaxSteps { t, steps, stiff } => {
                write!(
                    f,
                    "gave up after {steps} steps at t = {} (raise Options::max_steps)",
                    num(*t)
                )?;
                if *stiff {
                    f.write_str(
                        "; the problem is stiff (most steps were limited by the stability of the \
                         explicit method, not by its accuracy): try Solver::Rodas4",
                    )?;
                }
                Ok(())
            }
            SimError::NonFiniteVariable { t, variable, value } => write!(
                f,
                "variable `{variable}` is {} at t = {} (the states are finite there; \
                 check the equation that gives `{variable}`)",
                non_finite_cause(*value),
                num(*t)
            ),
            SimError::NonFiniteInput { kind, name, value } => {
                write!(f, "the {kind} `{name}` is {value}; it must be finite")
            }
            SimError::Options(e) => write!(f, "invalid options: {e}"),
            SimError::Setup(e) => write!(f, "invalid input: {e}"),
            SimError::Loss(e) => write!(f, "invalid loss: {e}"),
            SimError::Request(e) => write!(f, "invalid sensitivity request: {e}"),
            SimError::UnknownName { kind, name, valid } => {
                write!(f, "unknown {kind} `{name}`; valid {kind} names: ")?;
                if valid.is_empty() {
                    f.write_str("(none)")
                } else {
                    f.write_str(&valid.join(", "))
                }
            }
            SimError::OutOfSpan { t, t0, t1 } => write!(
                f,
                "time {} is outside the solved span [{}, {}]",
                num(*t),
                num(*t0),
                num(*t1)
            ),
            SimError::Chattering {
                t,
                relation,
                switches,
                within,
            } => write!(
                f,
                "the relation `{relation}` switched {switches} times in a row within {} of each other, the last at t = {}: the model chatters there (Zeno behaviour, such as a bouncing ball coming to rest or `sign(v)` friction holding a mass at v = 0); model the state it settles in (a `discrete` mode that holds the body at rest) or end the simulation before this time",
                num(*within),
                num(*t)
            ),
            SimError::EventIteration {
                t,
                passes,
                conditions,
            } => write!(
                f,
                "the event iteration at t = {} did not settle: after {passes} passes {} kept changing (the `when` clauses and relations switch each other on and off{})",
                num(*t),
                conditions.join(", "),
                if *passes < crate::events::MAX_EVENT_PASSES {
                    ", and came back to a state they had left"
                } else {
                    ""
                }
            ),
            SimError::GrazingEvent { t, relation } => write!(
                f,
                "the relation `{relation}` touched zero without crossing at t = {}: the time of this event has no derivative, so the sensitivities are undefined there (move a parameter or the span slightly)",
                num(*t)
            ),
            SimError::Model { t, source } => {
                write!(f, "model evaluation failed at t = {}: {source}", num(*t))
            }
        }
    }
}

impl From<OptionsError> for SimError {
    fn from(e: OptionsError) -> Self {
        SimError::Options(e)
    }
}

impl From<SetupError> for SimError {
    fn from(e: SetupError) -> Self {
        SimError::Setup(e)
    }
}

impl From<LossError> for SimError {
    fn from(e: LossError) -> Self {
        SimError::Loss(e)
    }
}

impl From<RequestError> for SimError {
    fn from(e: RequestError) -> Self {
        SimError::Request(e)
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Model { source, .. } => Some(source),
            SimError::Options(e) => Some(e),
            SimError::Setup(e) => Some(e),
            SimError::Loss(e) => Some(e),
            SimError::Request(e) => Some(e),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_print_plainly_unless_tiny_or_huge() {
        let shown = |x: f64| num(x).to_string();
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(2.25), "2.25");
        assert_eq!(shown(-1e-4), "-0.0001");
        assert_eq!(shown(123456.5), "123456.5");
        assert_eq!(shown(1e6), "1e6");
        assert_eq!(shown(1e-295), "1e-295");
        assert_eq!(shown(-2.5e300), "-2.5e300");
        assert_eq!(shown(f64::NAN), "NaN");
        let e = SimError::MaxSteps {
            t: 1e-295,
            steps: 7,
            stiff: false,
        };
        assert_eq!(
            e.to_string(),
            "gave up after 7 steps at t = 1e-295 (raise Options::max_steps)"
        );
    }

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
        let e = SimError::from(OptionsError::NotPositive {
            option: "rtol",
            value: 0.0,
        });
        assert_eq!(
            e.to_string(),
            "invalid options: rtol must be positive and finite, got 0"
        );
        let source = std::error::Error::source(&e).expect("the wrapped error");
        assert_eq!(
            source.to_string(),
            "rtol must be positive and finite, got 0"
        );
    }
}
