//! Errors of a sensitivity request ([`RequestError`]): what to
//! differentiate with respect to, and how.

use std::fmt;

/// A sensitivity request that cannot be run as asked.
#[derive(Debug, Clone, PartialEq)]
pub enum RequestError {
    /// Forward mode was asked for a number of directions per pass that it
    /// does not run.
    ForwardWidth {
        /// The width asked for.
        width: usize,
        /// The widths forward mode runs.
        widths: &'static [usize],
    },
    /// A range of parameter indices beyond the parameter vector.
    ParameterRange {
        /// Start of the range.
        start: usize,
        /// End of the range (exclusive).
        end: usize,
        /// The length of the parameter vector.
        parameters: usize,
    },
    /// A parameter Jacobian asked with respect to something that is not a
    /// parameter.
    NotAParameter {
        /// The direction, e.g. `initial value of state `x``.
        direction: String,
    },
    /// Trajectory sensitivities asked of a solve that saves after every
    /// step: each pass takes its own steps, so the save times must be given.
    NeedsSaveTimes,
}

impl fmt::Display for RequestError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RequestError::ForwardWidth { width, widths } => write!(
                f,
                "forward mode runs {width} directions per pass; the widths are {}",
                widths
                    .iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            RequestError::ParameterRange {
                start,
                end,
                parameters,
            } => write!(
                f,
                "parameter range {start}..{end} is outside the {parameters} parameters"
            ),
            RequestError::NotAParameter { direction } => write!(
                f,
                "the parameter Jacobian is taken with respect to parameters; {direction} is not one"
            ),
            RequestError::NeedsSaveTimes => f.write_str(
                "trajectory_sensitivities needs given save times (saveat or saveat_every): \
                 every pass takes its own steps",
            ),
        }
    }
}

impl std::error::Error for RequestError {}
