//! What can be wrong with measured experiments, and where: a position in a
//! CSV file or the manifest, or the experiment (and variable, sample) of
//! data built in code.

use crate::error::num;
use crate::files::FileError;
use std::fmt;
use std::io;
use std::path::PathBuf;

/// Where a problem of a dataset is.
#[derive(Debug, Clone, PartialEq)]
pub enum Location {
    /// A position in a file, shown as `path:line:column`, both 1-based. In
    /// a CSV file the column is the field number (the time is field 1); in
    /// the manifest it is the column serde_json counts (bytes from the
    /// start of the line, the character at fault included).
    File {
        /// The file.
        path: PathBuf,
        /// Line, from 1.
        line: usize,
        /// Column, from 1 (see above).
        column: usize,
    },
    /// Data built in code (no file): the experiment, and where it applies
    /// the measured variable and the sample (an index into the times).
    Code {
        /// The experiment's name.
        experiment: Box<str>,
        /// The measured variable.
        variable: Option<Box<str>>,
        /// The index of the sample (into [`crate::train::Experiment::times`]).
        sample: Option<usize>,
    },
}

impl Location {
    /// The place in a few words, for a second place in one message:
    /// `line 4` in a file, `sample 2` in code.
    fn short(&self) -> String {
        match self {
            Location::File { line, .. } => format!("line {line}"),
            Location::Code {
                sample: Some(k), ..
            } => format!("sample {k}"),
            Location::Code { experiment, .. } => format!("experiment `{experiment}`"),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File { path, line, column } => {
                write!(f, "{}:{line}:{column}", path.display())
            }
            Location::Code {
                experiment,
                variable,
                sample,
            } => {
                write!(f, "experiment `{experiment}`")?;
                if let Some(v) = variable {
                    write!(f, ", variable `{v}`")?;
                }
                if let Some(k) = sample {
                    write!(f, ", sample {k}")?;
                }
                Ok(())
            }
        }
    }
}

/// The message of a number out of its range: `{what} is {value}; it must be {rule}`.
pub(super) fn out_of_range(what: &str, value: f64, rule: &str) -> String {
    format!("{what} is {}; it must be {rule}", num(value))
}

/// Why a dataset could not be read, built or checked against a model.
///
/// Every variant but [`DatasetError::Read`] and [`DatasetError::Write`]
/// says where ([`Location`]); the message starts with it.
#[derive(Debug)]
pub enum DatasetError {
    /// A file (a CSV file or the manifest) could not be read.
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// A data file named in the manifest could not be read.
    DataFile {
        /// The manifest's entry of the experiment.
        at: Location,
        /// The file as the manifest names it.
        file: String,
        /// The file relative to the manifest's folder.
        resolved: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// Writing a CSV file failed.
    Write(FileError),
    /// The manifest is not JSON, or not of the manifest's shape (an
    /// unknown field, a missing `experiments`, a key given twice, ...):
    /// serde_json's message.
    Json {
        /// Where serde_json stopped.
        at: Location,
        /// serde_json's message, without its position.
        message: String,
    },
    /// A CSV file whose first line is empty: it has no header.
    NoHeader {
        /// Line 1.
        at: Location,
    },
    /// A CSV header whose first column is not `time`.
    FirstColumn {
        /// Line 1, column 1.
        at: Location,
        /// The first column's name.
        found: String,
    },
    /// A measured variable's (a column's) name is unusable: empty, `time`,
    /// with a line break, or with an unmatched quote.
    BadName {
        /// The column (in code, the variable).
        at: Location,
        /// Why.
        reason: &'static str,
    },
    /// A measured variable is listed twice.
    DuplicateName {
        /// The second column (in code, the variable).
        at: Location,
        /// The name.
        name: String,
    },
    /// No measured variables (a header of `time` alone).
    NoVariables {
        /// The header (in code, the experiment).
        at: Location,
    },
    /// No samples.
    NoSamples {
        /// The header (in code, the experiment).
        at: Location,
    },
    /// A blank line between samples (only trailing blank lines are allowed).
    BlankLine {
        /// The blank line.
        at: Location,
    },
    /// A row, or a list of values, of the wrong length: `{found} {what}
    /// for {expected} {of}`.
    Count {
        /// In a CSV file, the first missing or extra cell.
        at: Location,
        /// How many were given.
        found: usize,
        /// What was counted (`cells`, `weights`, ...).
        what: &'static str,
        /// How many are needed.
        expected: usize,
        /// What they are needed for.
        of: &'static str,
    },
    /// A row without a time (an empty first cell).
    MissingTime {
        /// The time cell.
        at: Location,
    },
    /// A cell that is not a number.
    NotANumber {
        /// The cell.
        at: Location,
        /// Its text.
        text: String,
    },
    /// A sample that is NaN or infinite (a missing sample is an empty cell,
    /// `None` in code).
    NotFinite {
        /// The sample.
        at: Location,
        /// Its value.
        value: f64,
    },
    /// A time that is NaN or infinite.
    BadTime {
        /// The time cell (in code, the sample).
        at: Location,
        /// Its value.
        value: f64,
    },
    /// A time not after the one before it.
    Unsorted {
        /// The later sample.
        at: Location,
        /// Its time.
        time: f64,
        /// The time before it.
        previous: f64,
        /// Where that is.
        previous_at: Location,
    },
    /// A sample time outside the simulated span `[t0, t1]`.
    OutOfSpan {
        /// The sample.
        at: Location,
        /// Its time.
        time: f64,
        /// Start of the span.
        t0: f64,
        /// End of the span.
        t1: f64,
    },
    /// A parameter override, an initial value, t0, t1, a weight or a noise
    /// out of its range.
    Setting {
        /// The experiment (its manifest entry if it has one).
        at: Location,
        /// What is out of range, e.g. ``parameter `k` ``.
        setting: String,
        /// Its value.
        value: f64,
        /// Its range, e.g. `finite and > 0`.
        rule: String,
    },
    /// A name the model (or the solution) does not have.
    Unknown {
        /// The CSV column (`file:1:column`), the manifest's entry or the
        /// experiment in code.
        at: Location,
        /// `variable`, `parameter` or `state`.
        kind: &'static str,
        /// The name given.
        name: String,
        /// Every valid name of that kind.
        valid: Vec<&'static str>,
    },
    /// A dataset without experiments.
    NoExperiments {
        /// The manifest's `experiments`, if read from one.
        at: Option<Location>,
    },
    /// Two experiments of one name.
    DuplicateExperiment {
        /// The second.
        at: Location,
        /// The name.
        name: String,
    },
    /// The manifest gives a noise to some but not all variables that an
    /// experiment measures.
    PartialNoise {
        /// The experiment's entry.
        at: Location,
        /// The experiment.
        experiment: String,
        /// A measured variable with a noise.
        with: String,
        /// A measured variable without.
        without: String,
    },
    /// The manifest's `variables` names a variable that no experiment measures.
    Unmeasured {
        /// The manifest's `variables`.
        at: Location,
        /// The name.
        name: String,
        /// Every measured variable, in order of first appearance.
        measured: Vec<String>,
    },
}

impl fmt::Display for DatasetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use DatasetError as E;
        match self {
            E::Read { path, source } => write!(f, "{}: cannot read: {source}", path.display()),
            E::DataFile {
                at,
                file,
                resolved,
                source,
            } => write!(
                f,
                "{at}: cannot read the data file `{file}` ({}): {source}",
                resolved.display()
            ),
            E::Write(e) => write!(f, "{e}"),
            E::Json { at, message } => write!(f, "{at}: {message}"),
            E::NoHeader { at } => write!(
                f,
                "{at}: no header: the first line must name the columns, `time,<variable>,...`"
            ),
            E::FirstColumn { at, found } => {
                write!(f, "{at}: the first column is `{found}`; it must be `time`")
            }
            E::BadName { at, reason } => write!(f, "{at}: {reason}"),
            E::DuplicateName { at, name } => write!(
                f,
                "{at}: `{name}` is measured twice; list each variable once"
            ),
            E::NoVariables { at } => write!(
                f,
                "{at}: no measured variables: name at least one after `time`"
            ),
            E::NoSamples { at } => write!(f, "{at}: no samples"),
            E::BlankLine { at } => write!(
                f,
                "{at}: a blank line between samples; only trailing blank lines are allowed"
            ),
            E::Count {
                at,
                found,
                what,
                expected,
                of,
            } => write!(f, "{at}: {found} {what} for {expected} {of}"),
            E::MissingTime { at } => write!(f, "{at}: no time: every row needs its time"),
            E::NotANumber { at, text } => write!(f, "{at}: `{text}` is not a number"),
            E::NotFinite { at, value } if value.is_nan() => write!(
                f,
                "{at}: NaN where no gap is allowed: leave the cell empty (None in code) for a missing sample"
            ),
            E::NotFinite { at, value } => write!(
                f,
                "{at}: the sample is {}; a measured value must be finite",
                num(*value)
            ),
            E::BadTime { at, value } => {
                write!(f, "{at}: the time is {}; it must be finite", num(*value))
            }
            E::Unsorted {
                at,
                time,
                previous,
                previous_at,
            } => {
                let relation = if time == previous {
                    "repeats"
                } else {
                    "is before"
                };
                write!(
                    f,
                    "{at}: time {} {relation} time {} of {}; the times must increase strictly",
                    num(*time),
                    num(*previous),
                    previous_at.short()
                )
            }
            E::OutOfSpan { at, time, t0, t1 } => write!(
                f,
                "{at}: time {} is outside the simulated span [{}, {}]",
                num(*time),
                num(*t0),
                num(*t1)
            ),
            E::Setting {
                at,
                setting,
                value,
                rule,
            } => write!(f, "{at}: {}", out_of_range(setting, *value, rule)),
            E::Unknown {
                at,
                kind,
                name,
                valid,
            } => {
                write!(f, "{at}: unknown {kind} `{name}`; valid {kind} names: ")?;
                if valid.is_empty() {
                    f.write_str("(none)")
                } else {
                    f.write_str(&valid.join(", "))
                }
            }
            E::NoExperiments { at: None } => {
                write!(f, "the dataset has no experiments; give at least one")
            }
            E::NoExperiments { at: Some(at) } => {
                write!(f, "{at}: `experiments` is empty; list at least one")
            }
            E::DuplicateExperiment { at, name } => write!(
                f,
                "{at}: a second experiment named `{name}`; experiment names must be unique"
            ),
            E::PartialNoise {
                at,
                experiment,
                with,
                without,
            } => write!(
                f,
                "{at}: experiment `{experiment}` measures `{with}` with a noise but `{without}` without; give every variable it measures a noise, or none"
            ),
            E::Unmeasured { at, name, measured } => write!(
                f,
                "{at}: `variables` sets `{name}`, which no experiment measures (measured: {})",
                measured.join(", ")
            ),
        }
    }
}

impl std::error::Error for DatasetError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DatasetError::Read { source, .. } | DatasetError::DataFile { source, .. } => {
                Some(source)
            }
            DatasetError::Write(e) => Some(e),
            _ => None,
        }
    }
}
