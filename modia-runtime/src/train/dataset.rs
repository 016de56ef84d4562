//! Measured experiments to fit a model to: what each simulates (parameter
//! overrides, initial values, the span `[t0, t1]`) and what was measured
//! (variables at sample times, with gaps), read from CSV files and a JSON
//! manifest or built in code, and checked against a model's names before
//! any training.
//!
//! An [`Experiment`] is valid once built: strictly increasing finite
//! times inside its span, finite samples (a missing one is `None`, never
//! NaN), unique variable names. A [`Dataset`] is a list of experiments with
//! unique names; [`Dataset::check`] compares every name with a model's.
//! Errors ([`DatasetError`]) say where: `file:line:column` for data read
//! from files, the experiment and variable for data built in code.
//!
//! ```
//! use modia_runtime::train::{Dataset, Experiment};
//!
//! let step = Experiment::new("step", &["x"], vec![0.5, 1.0, 1.5], vec![
//!     vec![Some(1.0)],
//!     vec![None], // a gap
//!     vec![Some(3.0)],
//! ])?
//! .with_parameter("k", 1.5)?
//! .ending_at(2.0)?;
//! assert_eq!((step.t0(), step.t1()), (0.0, 2.0));
//! let data = Dataset::new(vec![step])?;
//! // The standard deviation of the samples present, 1 and 3:
//! assert_eq!(data.scales(), [("x".to_string(), 1.0)]);
//!
//! let bad = Experiment::new("bad", &["x"], vec![0.0, 1.0], vec![vec![Some(1.0)], vec![Some(f64::NAN)]]);
//! assert_eq!(
//!     bad.unwrap_err().to_string(),
//!     "experiment `bad`, variable `x`, sample 1: NaN where no gap is allowed: \
//!      leave the cell empty (None in code) for a missing sample"
//! );
//! # Ok::<(), modia_runtime::train::DatasetError>(())
//! ```
//!
//! The manifest lists the experiments, each with its CSV file (relative to
//! the manifest's folder); `t0` and `variables` at the top are defaults for
//! every experiment:
//!
//! ```
//! use modia_runtime::train::Dataset;
//!
//! let dir = std::env::temp_dir().join(format!("modia-dataset-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! std::fs::write(dir.join("step.csv"), "time,x\n0.5,0.39\n1.0,\n1.5,0.78\n")?;
//! std::fs::write(dir.join("manifest.json"), r#"{
//!   "variables": { "x": { "weight": 2.0, "noise": 0.01 } },
//!   "experiments": [
//!     { "name": "step", "file": "step.csv", "parameters": { "k": 1.5 }, "t1": 2.0 }
//!   ]
//! }"#)?;
//! let data = Dataset::read_manifest(&dir.join("manifest.json"))?;
//! let step = &data.experiments()[0];
//! assert_eq!(step.parameters(), [("k".to_string(), 1.5)]);
//! assert_eq!((step.weights(), step.noise()), (&[2.0][..], Some(&[0.01][..])));
//! assert_eq!(step.samples()[1], [None]);
//! assert_eq!(step.source(), Some(dir.join("step.csv").as_path()));
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod manifest;

pub use error::{DatasetError, Location};

use super::csv;
use crate::error::num;
use crate::{Model, Solution};
use std::path::{Path, PathBuf};

/// A range a number must be in, and how messages say it.
#[derive(Clone, Copy)]
struct Rule {
    text: &'static str,
    holds: fn(f64) -> bool,
}

/// Parameter overrides, initial values, t0 and t1.
const FINITE: Rule = Rule {
    text: "finite",
    holds: f64::is_finite,
};
/// Weights.
const WEIGHT: Rule = Rule {
    text: "finite and >= 0",
    holds: |v| v.is_finite() && v >= 0.0,
};
/// Noise standard deviations.
const NOISE: Rule = Rule {
    text: "finite and > 0",
    holds: |v| v.is_finite() && v > 0.0,
};

/// Where an experiment's data came from, for the locations of errors.
/// It is not part of what an experiment is: two experiments of equal
/// contents are equal wherever they were read from.
#[derive(Debug, Clone, Default)]
struct Origin {
    /// The CSV file, and the line of the first sample in it.
    csv: Option<(PathBuf, usize)>,
    /// The experiment's entry in the manifest.
    manifest: Option<Location>,
}

impl PartialEq for Origin {
    fn eq(&self, _: &Origin) -> bool {
        true
    }
}

/// One experiment: what is simulated (parameter overrides, initial values,
/// start and end time) and what was measured (variables at sample times).
///
/// Equality compares the contents, not where they were read from.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    name: String,
    origin: Origin,
    parameters: Vec<(String, f64)>,
    init: Vec<(String, f64)>,
    t0: f64,
    t1: f64,
    times: Vec<f64>,
    variables: Vec<String>,
    samples: Vec<Vec<Option<f64>>>,
    weights: Vec<f64>,
    noise: Option<Vec<f64>>,
}

impl Experiment {
    /// The measured `variables` at strictly increasing, finite `times`:
    /// `samples[k][j]` is variable `j` at `times[k]`, `None` where it is
    /// missing (a gap; NaN is never a sample).
    ///
    /// The span starts at 0 (or at the first time, if that is negative)
    /// and ends at the last time; see [`Experiment::starting_at`] and
    /// [`Experiment::ending_at`]. Every weight is 1, no noise is given, no
    /// parameter or initial value is overridden.
    ///
    /// Errors name the experiment, the variable and the sample index: no
    /// times or variables, a variable named twice (or empty, or `time`),
    /// rows of the wrong length, a time that is not finite or not after
    /// the one before, a sample that is not finite.
    pub fn new(
        name: &str,
        variables: &[&str],
        times: Vec<f64>,
        samples: Vec<Vec<Option<f64>>>,
    ) -> Result<Self, DatasetError> {
        let table = csv::Table {
            variables: variables.iter().map(|v| v.to_string()).collect(),
            times,
            samples,
            first_line: csv::FIRST_SAMPLE_LINE,
        };
        Experiment::build(name, Origin::default(), table)
    }

    /// The measured `variables` of `solution` at its save points, every
    /// sample present: synthetic measurements, e.g. for tests. Where an
    /// event saved a time twice (the state before and after it), the
    /// sample after it is kept. An unknown name is an error listing the
    /// solution's variables.
    pub fn from_solution(
        name: &str,
        solution: &Solution,
        variables: &[&str],
    ) -> Result<Self, DatasetError> {
        let columns = variables
            .iter()
            .map(|v| {
                solution.get(v).ok_or_else(|| DatasetError::Unknown {
                    at: Location::Code {
                        experiment: name.into(),
                        variable: None,
                        sample: None,
                    },
                    kind: "variable",
                    name: v.to_string(),
                    valid: solution.names().to_vec(),
                })
            })
            .collect::<Result<Vec<&[f64]>, _>>()?;
        let t = solution.t();
        let kept: Vec<usize> = (0..t.len())
            .filter(|&k| t.get(k + 1) != Some(&t[k]))
            .collect();
        let times = kept.iter().map(|&k| t[k]).collect();
        let samples = kept
            .iter()
            .map(|&k| columns.iter().map(|c| Some(c[k])).collect())
            .collect();
        Experiment::new(name, variables, times, samples)
    }

    /// Reads a CSV file of measurements: a header `time,<variable>,...`
    /// (names may be double-quoted as [`Solution::write_csv`] writes them,
    /// e.g. `"der(x)"` or `"C[3].v"`; the first column must be `time`),
    /// optionally the row of units that [`Solution::write_csv`] writes
    /// for a model with units (starting with `"s"`, skipped), then one row
    /// per sample, cells separated by commas with optional
    /// surrounding whitespace, an empty cell for a missing sample; blank
    /// lines may follow the last row. The span and weights are those of
    /// [`Experiment::new`].
    ///
    /// Errors say `file:line:field` (the field number, the time being 1).
    pub fn read_csv(name: &str, path: &Path) -> Result<Self, DatasetError> {
        let table = csv::read(path)?;
        let origin = Origin {
            csv: Some((path.to_owned(), table.first_line)),
            manifest: None,
        };
        Experiment::build(name, origin, table)
    }

    /// Writes the measurements as CSV, the form [`Experiment::read_csv`]
    /// reads (numbers in the shortest form that reads back to the same
    /// `f64`, an empty cell for a gap), atomically
    /// ([`crate::files::write_atomic`]). The overrides, span, weights and
    /// noise are not part of the file (they are the manifest's).
    pub fn write_csv(&self, path: &Path) -> Result<(), DatasetError> {
        csv::write(path, &self.variables, &self.times, &self.samples)
    }

    /// The experiment of `table`, checked.
    fn build(name: &str, origin: Origin, table: csv::Table) -> Result<Self, DatasetError> {
        let n = table.variables.len();
        let mut e = Experiment {
            name: name.to_string(),
            origin,
            parameters: Vec::new(),
            init: Vec::new(),
            t0: 0.0,
            t1: 0.0,
            times: table.times,
            variables: table.variables,
            samples: table.samples,
            weights: vec![1.0; n],
            noise: None,
        };
        e.check_variables()?;
        e.check_samples()?;
        e.t0 = e.times[0].min(0.0);
        e.t1 = e.times[e.times.len() - 1];
        Ok(e)
    }

    /// Where sample `sample` (or the header) of variable `variable` (or
    /// the time) is: its CSV cell, or the experiment, variable and sample.
    fn at(&self, sample: Option<usize>, variable: Option<usize>) -> Location {
        match &self.origin.csv {
            Some((path, first_line)) => Location::File {
                path: path.clone(),
                line: sample.map_or(1, |k| first_line + k),
                column: variable.map_or(1, |j| j + 2),
            },
            None => Location::Code {
                experiment: self.name.as_str().into(),
                variable: variable.map(|j| self.variables[j].as_str().into()),
                sample,
            },
        }
    }

    /// Where the experiment's settings are: its manifest entry, or the
    /// experiment.
    fn settings_at(&self) -> Location {
        self.origin.manifest.clone().unwrap_or(Location::Code {
            experiment: self.name.as_str().into(),
            variable: None,
            sample: None,
        })
    }

    /// `value` if it satisfies `rule`, an error naming `setting` otherwise.
    fn require(&self, setting: &str, value: f64, rule: Rule) -> Result<f64, DatasetError> {
        if (rule.holds)(value) {
            Ok(value)
        } else {
            Err(self.out_of_range(setting, value, rule.text.to_string()))
        }
    }

    /// The error of `setting` at `value`, which is not `rule`.
    fn out_of_range(&self, setting: &str, value: f64, rule: String) -> DatasetError {
        DatasetError::Setting {
            at: self.settings_at(),
            setting: setting.to_string(),
            value,
            rule,
        }
    }

    /// The first unusable variable name (none, empty, `time`, with a line
    /// break, or named twice), as an error.
    fn check_variables(&self) -> Result<(), DatasetError> {
        if self.variables.is_empty() {
            return Err(DatasetError::NoVariables {
                at: self.at(None, None),
            });
        }
        for (j, name) in self.variables.iter().enumerate() {
            let reason = if name.is_empty() {
                Some("a measured variable without a name")
            } else if name == "time" {
                Some("`time` names the time column; it cannot be a measured variable")
            } else if name.contains(['\n', '\r']) {
                Some("a variable name with a line break")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(DatasetError::BadName {
                    at: self.at(None, Some(j)),
                    reason,
                });
            }
            if self.variables[..j].contains(name) {
                return Err(DatasetError::DuplicateName {
                    at: self.at(None, Some(j)),
                    name: name.clone(),
                });
            }
        }
        Ok(())
    }

    /// The first problem of the samples (none, rows of the wrong length,
    /// a time not finite or not after the one before, a sample not
    /// finite), row by row, as an error.
    fn check_samples(&self) -> Result<(), DatasetError> {
        if self.times.is_empty() {
            return Err(DatasetError::NoSamples {
                at: self.at(None, None),
            });
        }
        let n = self.variables.len();
        if self.samples.len() != self.times.len() {
            return Err(DatasetError::Count {
                at: self.at(None, None),
                found: self.samples.len(),
                what: "sample rows",
                expected: self.times.len(),
                of: "times",
            });
        }
        for (k, (&time, row)) in self.times.iter().zip(&self.samples).enumerate() {
            if row.len() != n {
                return Err(DatasetError::Count {
                    at: self.at(Some(k), None),
                    found: row.len(),
                    what: "values",
                    expected: n,
                    of: "variables",
                });
            }
            if !time.is_finite() {
                return Err(DatasetError::BadTime {
                    at: self.at(Some(k), None),
                    value: time,
                });
            }
            if k > 0 && time <= self.times[k - 1] {
                return Err(DatasetError::Unsorted {
                    at: self.at(Some(k), None),
                    time,
                    previous: self.times[k - 1],
                    previous_at: self.at(Some(k - 1), None),
                });
            }
            if let Some(j) = row.iter().position(|v| v.is_some_and(|v| !v.is_finite())) {
                return Err(DatasetError::NotFinite {
                    at: self.at(Some(k), Some(j)),
                    value: row[j].unwrap_or_default(),
                });
            }
        }
        Ok(())
    }

    /// The first sample outside `[t0, t1]`, as an error.
    fn check_span(&self, t0: f64, t1: f64) -> Result<(), DatasetError> {
        match self.times.iter().position(|t| !(t0..=t1).contains(t)) {
            Some(k) => Err(DatasetError::OutOfSpan {
                at: self.at(Some(k), None),
                time: self.times[k],
                t0,
                t1,
            }),
            None => Ok(()),
        }
    }

    /// Sets `name` to `value` in `list` (replacing an earlier value).
    fn set(list: &mut Vec<(String, f64)>, name: &str, value: f64) {
        match list.iter_mut().find(|(n, _)| n == name) {
            Some(entry) => entry.1 = value,
            None => list.push((name.to_string(), value)),
        }
    }

    /// Simulates the experiment with parameter `name` at `value` (finite);
    /// a second call for one name replaces the value.
    pub fn with_parameter(mut self, name: &str, value: f64) -> Result<Self, DatasetError> {
        self.require(&format!("parameter `{name}`"), value, FINITE)?;
        Experiment::set(&mut self.parameters, name, value);
        Ok(self)
    }

    /// Starts state `name` at `value` (finite) instead of its `init`; a
    /// second call for one name replaces the value.
    pub fn with_init(mut self, name: &str, value: f64) -> Result<Self, DatasetError> {
        self.require(&format!("the initial value of `{name}`"), value, FINITE)?;
        Experiment::set(&mut self.init, name, value);
        Ok(self)
    }

    /// Starts the simulation at `t0` (finite, not after any sample time
    /// nor after [`Experiment::t1`]; the default is 0).
    pub fn starting_at(mut self, t0: f64) -> Result<Self, DatasetError> {
        self.require("t0", t0, FINITE)?;
        if t0 > self.t1 {
            return Err(self.out_of_range("t0", t0, format!("<= t1 = {}", num(self.t1))));
        }
        self.check_span(t0, self.t1)?;
        self.t0 = t0;
        Ok(self)
    }

    /// Ends the simulation at `t1` (finite, not before any sample time nor
    /// before [`Experiment::t0`]; the default is the last sample time).
    pub fn ending_at(mut self, t1: f64) -> Result<Self, DatasetError> {
        self.require("t1", t1, FINITE)?;
        if t1 < self.t0 {
            return Err(self.out_of_range("t1", t1, format!(">= t0 = {}", num(self.t0))));
        }
        self.check_span(self.t0, t1)?;
        self.t1 = t1;
        Ok(self)
    }

    /// Weighs the variables' errors (one weight per measured variable, in
    /// order, each finite and >= 0; the default is 1).
    pub fn weighted(mut self, weights: &[f64]) -> Result<Self, DatasetError> {
        self.per_variable(weights, "weights", "the weight", WEIGHT)?;
        self.weights = weights.to_vec();
        Ok(self)
    }

    /// Gives the measurement noise's standard deviation of every measured
    /// variable (in order, each finite and > 0); by default none is given.
    pub fn with_noise(mut self, sigma: &[f64]) -> Result<Self, DatasetError> {
        self.per_variable(sigma, "noise values", "the noise", NOISE)?;
        self.noise = Some(sigma.to_vec());
        Ok(self)
    }

    /// Checks that `values` has one entry per variable, each in `rule`.
    fn per_variable(
        &self,
        values: &[f64],
        what: &'static str,
        setting: &str,
        rule: Rule,
    ) -> Result<(), DatasetError> {
        if values.len() != self.variables.len() {
            return Err(DatasetError::Count {
                at: self.settings_at(),
                found: values.len(),
                what,
                expected: self.variables.len(),
                of: "measured variables",
            });
        }
        for (v, &value) in self.variables.iter().zip(values) {
            self.require(&format!("{setting} of `{v}`"), value, rule)?;
        }
        Ok(())
    }

    /// The experiment's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The CSV file it was read from, if any.
    pub fn source(&self) -> Option<&Path> {
        self.origin.csv.as_ref().map(|(path, _)| path.as_path())
    }

    /// The parameter overrides, in the order they were given.
    pub fn parameters(&self) -> &[(String, f64)] {
        &self.parameters
    }

    /// The initial values of states, in the order they were given.
    pub fn init(&self) -> &[(String, f64)] {
        &self.init
    }

    /// Start of the simulated span.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// End of the simulated span.
    pub fn t1(&self) -> f64 {
        self.t1
    }

    /// The sample times, strictly increasing, in `[t0, t1]`.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The measured variables.
    pub fn variables(&self) -> &[String] {
        &self.variables
    }

    /// `samples()[k][j]`: variable `j` at `times()[k]`, `None` where missing.
    pub fn samples(&self) -> &[Vec<Option<f64>>] {
        &self.samples
    }

    /// One weight per measured variable.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// One noise standard deviation per measured variable, if given.
    pub fn noise(&self) -> Option<&[f64]> {
        self.noise.as_deref()
    }

    /// The same experiment with the samples at times in `[from, to]` only
    /// (`t0`, `t1` and the settings unchanged; possibly no samples): the
    /// part of the data one shooting interval or one stage of a growing
    /// horizon fits. Errors about it still point at the samples' lines.
    pub fn window(&self, from: f64, to: f64) -> Experiment {
        let lo = self.times.partition_point(|&t| t < from);
        let hi = self.times.partition_point(|&t| t <= to).max(lo);
        let mut origin = self.origin.clone();
        if let Some((_, first_line)) = &mut origin.csv {
            *first_line += lo;
        }
        Experiment {
            name: self.name.clone(),
            origin,
            parameters: self.parameters.clone(),
            init: self.init.clone(),
            t0: self.t0,
            t1: self.t1,
            times: self.times[lo..hi].to_vec(),
            variables: self.variables.clone(),
            samples: self.samples[lo..hi].to_vec(),
            weights: self.weights.clone(),
            noise: self.noise.clone(),
        }
    }
}

/// A list of experiments with unique names.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    experiments: Vec<Experiment>,
}

impl Dataset {
    /// The dataset of `experiments`: at least one, names unique.
    pub fn new(experiments: Vec<Experiment>) -> Result<Self, DatasetError> {
        if experiments.is_empty() {
            return Err(DatasetError::NoExperiments { at: None });
        }
        for (k, e) in experiments.iter().enumerate() {
            if experiments[..k].iter().any(|f| f.name == e.name) {
                return Err(DatasetError::DuplicateExperiment {
                    at: e.settings_at(),
                    name: e.name.clone(),
                });
            }
        }
        Ok(Dataset { experiments })
    }

    /// The experiments, in order.
    pub fn experiments(&self) -> &[Experiment] {
        &self.experiments
    }

    /// Reads a JSON manifest and the CSV files it names (relative to the
    /// manifest's folder):
    ///
    /// ```json
    /// {
    ///   "t0": 0.0,
    ///   "variables": { "x": { "weight": 2.0, "noise": 0.01 } },
    ///   "experiments": [
    ///     { "name": "step", "file": "step.csv", "parameters": { "k": 1.5 },
    ///       "init": { "x": 0.0 }, "t0": 0.0, "t1": 5.0 }
    ///   ]
    /// }
    /// ```
    ///
    /// `experiments` is required, and each experiment's `name` and `file`;
    /// everything else is optional. The top-level `t0` is the default of
    /// every experiment's; a variable's `weight` (default 1) and `noise`
    /// apply to every experiment measuring it (an experiment has a noise
    /// for all its variables or for none). Unknown fields and keys given
    /// twice are errors; every error says `file:line:column`.
    pub fn read_manifest(path: &Path) -> Result<Self, DatasetError> {
        manifest::read(path)
    }

    /// Checks every name against model `M`: measured variables among
    /// [`Model::VARIABLES`], parameter overrides among
    /// [`Model::PARAMETERS`], initial values among [`Model::STATES`]. An
    /// unknown name is an error listing the valid ones, located at the CSV
    /// column (`file:1:column`) or the manifest's entry for data read from
    /// files.
    pub fn check<M: Model>(&self) -> Result<(), DatasetError> {
        // The compiler's own event signals (`$…`) are not results.
        let variables: Vec<&'static str> = M::VARIABLES
            .iter()
            .copied()
            .filter(|v| !v.starts_with('$'))
            .collect();
        for e in &self.experiments {
            let unknown = |at, kind, name: &str, valid: &[&'static str]| DatasetError::Unknown {
                at,
                kind,
                name: name.to_string(),
                valid: valid.to_vec(),
            };
            for (j, v) in e.variables.iter().enumerate() {
                if !variables.contains(&v.as_str()) {
                    return Err(unknown(e.at(None, Some(j)), "variable", v, &variables));
                }
            }
            let settings = [
                ("parameter", &e.parameters, M::PARAMETERS),
                ("state", &e.init, M::STATES),
            ];
            for (kind, list, valid) in settings {
                if let Some((name, _)) = list.iter().find(|(n, _)| !valid.contains(&n.as_str())) {
                    return Err(unknown(e.settings_at(), kind, name, valid));
                }
            }
        }
        Ok(())
    }

    /// The scale of every measured variable (over all experiments, in
    /// order of first appearance), to normalise a mean squared error: the
    /// standard deviation of its present samples (over their number, not
    /// one less); where that is 0 (one sample, or all equal), their mean
    /// absolute value; where that is 0 too (or no sample is present), 1.
    pub fn scales(&self) -> Vec<(String, f64)> {
        let mut values: Vec<(String, Vec<f64>)> = Vec::new();
        for e in &self.experiments {
            for (j, name) in e.variables.iter().enumerate() {
                let k = match values.iter().position(|(n, _)| n == name) {
                    Some(k) => k,
                    None => {
                        values.push((name.clone(), Vec::new()));
                        values.len() - 1
                    }
                };
                values[k]
                    .1
                    .extend(e.samples.iter().filter_map(|row| row[j]));
            }
        }
        values
            .into_iter()
            .map(|(name, x)| (name, scale(&x)))
            .collect()
    }

    /// A fingerprint of the whole dataset: FNV-1a (64 bits) over every
    /// name, override, initial value, span, time, sample (its bits; a gap
    /// is not a number), weight and noise, the same on every platform and
    /// run. Equal datasets have equal fingerprints (`-0.0` counts as
    /// `0.0`), so a training checkpoint can refuse a different dataset.
    pub fn fingerprint(&self) -> u64 {
        let mut h = Fnv::new();
        h.count(self.experiments.len());
        for e in &self.experiments {
            h.text(&e.name);
            for list in [&e.parameters, &e.init] {
                h.count(list.len());
                for (name, value) in list {
                    h.text(name);
                    h.number(*value);
                }
            }
            h.number(e.t0);
            h.number(e.t1);
            h.count(e.variables.len());
            e.variables.iter().for_each(|v| h.text(v));
            h.count(e.times.len());
            for (t, row) in e.times.iter().zip(&e.samples) {
                h.number(*t);
                for v in row {
                    match v {
                        Some(v) => {
                            h.bytes(&[1]);
                            h.number(*v);
                        }
                        None => h.bytes(&[0]),
                    }
                }
            }
            e.weights.iter().for_each(|w| h.number(*w));
            match &e.noise {
                Some(noise) => {
                    h.bytes(&[1]);
                    noise.iter().for_each(|s| h.number(*s));
                }
                None => h.bytes(&[0]),
            }
        }
        h.0
    }
}

/// The scale of one variable's samples (see [`Dataset::scales`]).
fn scale(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 1.0;
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let std = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let mean_abs = x.iter().map(|v| v.abs()).sum::<f64>() / n;
    [std, mean_abs]
        .into_iter()
        .find(|&s| s > 0.0)
        .unwrap_or(1.0)
}

/// FNV-1a, 64 bits, fed with unambiguous encodings.
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn count(&mut self, n: usize) {
        self.bytes(&(n as u64).to_le_bytes());
    }

    fn text(&mut self, s: &str) {
        self.count(s.len());
        self.bytes(s.as_bytes());
    }

    fn number(&mut self, x: f64) {
        let x = if x == 0.0 { 0.0 } else { x };
        self.bytes(&x.to_bits().to_le_bytes());
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::test_models::{Ball, Oscillator};
    use crate::{Options, Simulation, model};

    model! {
        /// A first-order lag of a sine: `T·y' = k·sin(t) − y`.
        model Lag {
            param T = 1.0, k = 2.0;
            var y(init = 0.0), u;
            equations { u = k * sin(time); T * der(y) = u - y; }
        }
    }

    /// A fresh, empty folder for one test (remove it at the end).
    pub(in crate::train) fn folder(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("modia-dataset-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// `text` written to `name` in `dir`; its path.
    pub(in crate::train) fn file(dir: &Path, name: &str, text: &str) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    /// The message of `e`, with the folder `dir` written `DIR` and the
    /// operating system's words for a missing file `NOT FOUND`.
    pub(in crate::train) fn message(e: DatasetError, dir: &Path) -> String {
        let missing = std::fs::read(dir.join("no-such-file")).unwrap_err();
        e.to_string()
            .replace(&dir.display().to_string(), "DIR")
            .replace(&missing.to_string(), "NOT FOUND")
    }

    /// Two variables at three times, with a gap.
    fn sample() -> Experiment {
        Experiment::new(
            "e",
            &["x", "der(x)"],
            vec![0.5, 1.0, 2.0],
            vec![
                vec![Some(1.0), Some(-0.5)],
                vec![None, Some(0.25)],
                vec![Some(3.0), None],
            ],
        )
        .unwrap()
    }

    #[test]
    fn an_experiment_in_code_has_the_default_span_weights_and_no_overrides() {
        let e = sample();
        assert_eq!((e.name(), e.source()), ("e", None));
        assert_eq!((e.t0(), e.t1()), (0.0, 2.0));
        assert_eq!(e.variables(), ["x", "der(x)"]);
        assert_eq!(e.times(), [0.5, 1.0, 2.0]);
        assert_eq!(e.samples()[1], [None, Some(0.25)]);
        assert_eq!(e.weights(), [1.0, 1.0]);
        assert_eq!(
            (e.noise(), e.parameters(), e.init()),
            (None, &[][..], &[][..])
        );
        // A negative first time starts the span there.
        let early = Experiment::new("early", &["x"], vec![-1.0, 1.0], vec![vec![None]; 2]);
        assert_eq!(early.unwrap().t0(), -1.0);
    }

    #[test]
    fn the_settings_are_kept_and_a_second_value_replaces_the_first() {
        let e = sample()
            .with_parameter("w", 2.0)
            .and_then(|e| e.with_parameter("w2", 3.0))
            .and_then(|e| e.with_parameter("w", 5.0))
            .and_then(|e| e.with_init("x", 0.5))
            .and_then(|e| e.starting_at(-1.0))
            .and_then(|e| e.ending_at(4.0))
            .and_then(|e| e.weighted(&[2.0, 0.0]))
            .and_then(|e| e.with_noise(&[0.1, 0.2]))
            .unwrap();
        let pairs = |v: &[(&str, f64)]| -> Vec<(String, f64)> {
            v.iter().map(|(n, x)| (n.to_string(), *x)).collect()
        };
        assert_eq!(e.parameters(), pairs(&[("w", 5.0), ("w2", 3.0)]));
        assert_eq!(e.init(), pairs(&[("x", 0.5)]));
        assert_eq!((e.t0(), e.t1()), (-1.0, 4.0));
        assert_eq!(e.weights(), [2.0, 0.0]);
        assert_eq!(e.noise(), Some(&[0.1, 0.2][..]));
    }

    /// The message of building `variables` at `times` with `samples`.
    fn new_error(variables: &[&str], times: Vec<f64>, samples: Vec<Vec<Option<f64>>>) -> String {
        Experiment::new("e", variables, times, samples)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn data_built_in_code_is_checked_and_the_error_names_experiment_variable_and_sample() {
        let one = || vec![vec![Some(1.0)]];
        let cases = [
            (
                new_error(&["x"], vec![], vec![]),
                "experiment `e`: no samples",
            ),
            (
                new_error(&[], vec![0.0], vec![vec![]]),
                "experiment `e`: no measured variables: name at least one after `time`",
            ),
            (
                new_error(&["x"], vec![0.0, 1.0], one()),
                "experiment `e`: 1 sample rows for 2 times",
            ),
            (
                new_error(&["x", "y"], vec![0.0], one()),
                "experiment `e`, sample 0: 1 values for 2 variables",
            ),
            (
                new_error(&["x"], vec![0.0, 2.0, 1.0], vec![vec![None]; 3]),
                "experiment `e`, sample 2: time 1 is before time 2 of sample 1; the times must increase strictly",
            ),
            (
                new_error(&["x"], vec![0.0, 0.5, 0.5], vec![vec![None]; 3]),
                "experiment `e`, sample 2: time 0.5 repeats time 0.5 of sample 1; the times must increase strictly",
            ),
            (
                new_error(&["x"], vec![f64::NAN], one()),
                "experiment `e`, sample 0: the time is NaN; it must be finite",
            ),
            (
                new_error(&["x", "y"], vec![0.0], vec![vec![None, Some(f64::NAN)]]),
                "experiment `e`, variable `y`, sample 0: NaN where no gap is allowed: leave the cell empty (None in code) for a missing sample",
            ),
            (
                new_error(&["x"], vec![0.0], vec![vec![Some(f64::NEG_INFINITY)]]),
                "experiment `e`, variable `x`, sample 0: the sample is -inf; a measured value must be finite",
            ),
            (
                new_error(&["x", "v", "x"], vec![0.0], vec![vec![None; 3]]),
                "experiment `e`, variable `x`: `x` is measured twice; list each variable once",
            ),
            (
                new_error(&["time"], vec![0.0], one()),
                "experiment `e`, variable `time`: `time` names the time column; it cannot be a measured variable",
            ),
            (
                new_error(&[""], vec![0.0], one()),
                "experiment `e`, variable ``: a measured variable without a name",
            ),
            (
                new_error(&["a\nb"], vec![0.0], one()),
                "experiment `e`, variable `a\nb`: a variable name with a line break",
            ),
        ];
        for (got, want) in cases {
            assert_eq!(got, want);
        }
    }

    #[test]
    fn settings_out_of_range_are_errors_naming_experiment_and_variable() {
        let err = |r: Result<Experiment, DatasetError>| r.unwrap_err().to_string();
        let cases = [
            (
                err(sample().with_parameter("w", f64::NAN)),
                "experiment `e`: parameter `w` is NaN; it must be finite",
            ),
            (
                err(sample().with_init("x", f64::INFINITY)),
                "experiment `e`: the initial value of `x` is inf; it must be finite",
            ),
            (
                err(sample().weighted(&[1.0])),
                "experiment `e`: 1 weights for 2 measured variables",
            ),
            (
                err(sample().weighted(&[1.0, -0.5])),
                "experiment `e`: the weight of `der(x)` is -0.5; it must be finite and >= 0",
            ),
            (
                err(sample().with_noise(&[0.0, 1.0])),
                "experiment `e`: the noise of `x` is 0; it must be finite and > 0",
            ),
            (
                err(sample().starting_at(0.75)),
                "experiment `e`, sample 0: time 0.5 is outside the simulated span [0.75, 2]",
            ),
            (
                err(sample().starting_at(f64::NAN)),
                "experiment `e`: t0 is NaN; it must be finite",
            ),
            (
                err(sample().ending_at(1.5)),
                "experiment `e`, sample 2: time 2 is outside the simulated span [0, 1.5]",
            ),
            (
                err(sample().window(5.0, 6.0).ending_at(-1.0)),
                "experiment `e`: t1 is -1; it must be >= t0 = 0",
            ),
            (
                err(sample().window(5.0, 6.0).starting_at(3.0)),
                "experiment `e`: t0 is 3; it must be <= t1 = 2",
            ),
        ];
        for (got, want) in cases {
            assert_eq!(got, want);
        }
    }

    #[test]
    fn a_window_keeps_the_samples_inside_and_the_span() {
        let e = sample().ending_at(3.0).unwrap();
        let w = e.window(0.75, 2.0);
        assert_eq!(w.times(), [1.0, 2.0]);
        assert_eq!(w.samples(), &e.samples()[1..]);
        assert_eq!((w.t0(), w.t1(), w.name()), (0.0, 3.0, "e"));
        assert_eq!(e.window(0.5, 0.5).times(), [0.5]);
        assert!(e.window(1.5, 1.9).times().is_empty());
        assert!(e.window(2.0, 1.0).times().is_empty());
        assert_eq!(e.window(f64::NEG_INFINITY, f64::INFINITY), e);
        // The samples of a window of a file keep their lines.
        let dir = folder("window");
        let path = file(&dir, "w.csv", "time,x\n0,1\n1,2\n2,3\n");
        let w = Experiment::read_csv("w", &path).unwrap().window(1.0, 2.0);
        assert_eq!(
            message(w.starting_at(1.5).unwrap_err(), &dir),
            "DIR/w.csv:3:1: time 1 is outside the simulated span [1.5, 2]"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn write_csv_then_read_csv_gives_the_same_experiment_bit_for_bit() {
        let e = Experiment::new(
            "run",
            &["x", "der(x)", "C[3].v"],
            vec![-0.0, 0.1, 1.0 / 3.0, 1e300],
            vec![
                vec![Some(0.1 + 0.2), None, Some(f64::MIN_POSITIVE)],
                vec![None, None, None],
                vec![Some(-0.0), Some(f64::from_bits(1)), Some(f64::MAX)],
                vec![Some(std::f64::consts::PI), Some(-1e-300), None],
            ],
        )
        .unwrap();
        let dir = folder("roundtrip");
        let path = dir.join("run.csv");
        e.write_csv(&path).unwrap();
        let back = Experiment::read_csv("run", &path).unwrap();
        assert_eq!(back, e);
        assert_eq!(back.source(), Some(path.as_path()));
        let bits = |e: &Experiment| -> Vec<Option<u64>> {
            let times = e.times().iter().map(|t| Some(t.to_bits()));
            let cells = e.samples().iter().flatten().map(|v| v.map(f64::to_bits));
            times.chain(cells).collect()
        };
        assert_eq!(bits(&back), bits(&e));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_values_of_a_csv_file_are_checked_with_file_line_and_field() {
        let dir = folder("values");
        let cases = [
            (
                "time,x,y\n0,1,2\n0.5,NaN,1\n",
                "DIR/m.csv:3:2: NaN where no gap is allowed: leave the cell empty (None in code) for a missing sample",
            ),
            (
                "time,x,y\n0,1,nan\n",
                "DIR/m.csv:2:3: NaN where no gap is allowed: leave the cell empty (None in code) for a missing sample",
            ),
            (
                "time,x\n0,inf\n",
                "DIR/m.csv:2:2: the sample is inf; a measured value must be finite",
            ),
            (
                "time,x\n0,1\nnan,1\n",
                "DIR/m.csv:3:1: the time is NaN; it must be finite",
            ),
            (
                "time,x\n0,1\n2,1\n1.5,1\n",
                "DIR/m.csv:4:1: time 1.5 is before time 2 of line 3; the times must increase strictly",
            ),
            (
                "time,x\n0,1\n1,1\n1.0,1\n",
                "DIR/m.csv:4:1: time 1 repeats time 1 of line 3; the times must increase strictly",
            ),
            (
                "time,x,\"der(x)\",x\n0,1,2,3\n",
                "DIR/m.csv:1:4: `x` is measured twice; list each variable once",
            ),
            (
                "time,x,time\n0,1,2\n",
                "DIR/m.csv:1:3: `time` names the time column; it cannot be a measured variable",
            ),
            (
                "time,x,\n0,1,2\n",
                "DIR/m.csv:1:3: a measured variable without a name",
            ),
            (
                "time\n0\n",
                "DIR/m.csv:1:1: no measured variables: name at least one after `time`",
            ),
            ("time,x\n\n\n", "DIR/m.csv:1:1: no samples"),
        ];
        for (text, want) in cases {
            let path = file(&dir, "m.csv", text);
            let got = message(Experiment::read_csv("m", &path).unwrap_err(), &dir);
            assert_eq!(got, want, "{text:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn from_solution_takes_the_save_points_and_lists_the_valid_names() {
        let sol = Simulation::new(Oscillator)
            .simulate(0.0, 1.0, &Options::default().saveat_every(0.25))
            .unwrap();
        let e = Experiment::from_solution("osc", &sol, &["x", "E"]).unwrap();
        assert_eq!(e.times(), sol.t());
        assert_eq!((e.t0(), e.t1()), (0.0, 1.0));
        for (k, row) in e.samples().iter().enumerate() {
            assert_eq!(row, &[Some(sol["x"][k]), Some(sol["E"][k])]);
        }
        let err = Experiment::from_solution("osc", &sol, &["x", "y"]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "experiment `osc`: unknown variable `y`; valid variable names: x, v, E, der(x), der(v)"
        );
        // The bounce saved twice (v before and after it): the sample after
        // it is kept.
        let sol = Simulation::new(Ball)
            .simulate(0.0, 1.0, &Options::default())
            .unwrap();
        let twice = sol.t().windows(2).position(|w| w[0] == w[1]).unwrap();
        let hit = (2.0 / 9.81f64).sqrt();
        assert!((sol.t()[twice] - hit).abs() < 1e-6);
        let v = &sol["v"];
        assert!(v[twice] < 0.0 && v[twice + 1] > 0.0);
        let e = Experiment::from_solution("ball", &sol, &["v"]).unwrap();
        assert_eq!(e.times().len(), sol.len() - 1);
        assert_eq!(e.times()[twice], sol.t()[twice]);
        assert_eq!(e.samples()[twice], [Some(v[twice + 1])]);
        assert_eq!(e.samples()[twice + 1], [Some(v[twice + 2])]);
    }

    #[test]
    fn a_dataset_needs_experiments_of_unique_names() {
        let err = Dataset::new(vec![]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "the dataset has no experiments; give at least one"
        );
        let err = Dataset::new(vec![sample(), sample().window(0.0, 1.0)]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "experiment `e`: a second experiment named `e`; experiment names must be unique"
        );
        let data = Dataset::new(vec![sample()]).unwrap();
        assert_eq!(data.experiments(), [sample()]);
    }

    #[test]
    fn check_compares_every_name_with_the_model() {
        let lag = Experiment::new("lag", &["y", "der(y)"], vec![1.0], vec![vec![None, None]])
            .and_then(|e| e.with_parameter("T", 0.5))
            .and_then(|e| e.with_init("y", 1.0))
            .unwrap();
        let data = Dataset::new(vec![lag.clone()]).unwrap();
        data.check::<Lag>().unwrap();
        let err = data.check::<Oscillator>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "experiment `lag`, variable `y`: unknown variable `y`; valid variable names: x, v, E, der(x), der(v)"
        );
        let cases = [
            (
                lag.clone().with_parameter("Tau", 1.0).unwrap(),
                "experiment `lag`: unknown parameter `Tau`; valid parameter names: T, k",
            ),
            (
                lag.clone().with_init("u", 1.0).unwrap(),
                "experiment `lag`: unknown state `u`; valid state names: y",
            ),
        ];
        for (e, want) in cases {
            let data = Dataset::new(vec![e]).unwrap();
            assert_eq!(data.check::<Lag>().unwrap_err().to_string(), want);
        }
        // A column of a file is named by its line and field.
        let dir = folder("check");
        let path = file(&dir, "osc.csv", "time,x,\"der(v)\",\"der(y)\"\n0,1,,\n");
        let data = Dataset::new(vec![Experiment::read_csv("osc", &path).unwrap()]).unwrap();
        assert_eq!(
            message(data.check::<Oscillator>().unwrap_err(), &dir),
            "DIR/osc.csv:1:4: unknown variable `der(y)`; valid variable names: x, v, E, der(x), der(v)"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn scales_are_standard_deviations_else_mean_magnitudes_else_one() {
        let a = Experiment::new(
            "a",
            &["x", "c", "z", "s"],
            vec![0.0, 1.0, 2.0],
            vec![
                vec![Some(1.0), Some(-2.0), Some(0.0), None],
                vec![Some(2.0), Some(-2.0), Some(0.0), Some(-3.0)],
                vec![None, None, Some(0.0), None],
            ],
        )
        .unwrap();
        let b = Experiment::new(
            "b",
            &["g", "x"],
            vec![0.5, 1.5],
            vec![vec![None, Some(4.0)], vec![None, Some(3.0)]],
        )
        .unwrap();
        let scales = Dataset::new(vec![a, b]).unwrap().scales();
        // x: 1, 2, 4, 3 with mean 2.5: variance (2.25 + 0.25 + 2.25 + 0.25) / 4.
        let want = [
            ("x", 1.25f64.sqrt()),
            ("c", 2.0),
            ("z", 1.0),
            ("s", 3.0),
            ("g", 1.0),
        ];
        assert_eq!(scales.len(), want.len());
        for ((name, got), (want_name, want)) in scales.iter().zip(want) {
            assert_eq!(name, want_name);
            assert!((got - want).abs() < 1e-15, "{name}: {got} against {want}");
        }
    }

    #[test]
    fn fnv_is_fnv_1a_64() {
        // The reference values of the FNV test suite.
        let hash = |s: &str| {
            let mut h = Fnv::new();
            h.bytes(s.as_bytes());
            h.0
        };
        assert_eq!(hash(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(hash("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(hash("foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn the_fingerprint_is_that_of_the_contents() {
        let fingerprint = |e: Experiment| Dataset::new(vec![e]).unwrap().fingerprint();
        let base = fingerprint(sample());
        assert_eq!(fingerprint(sample()), base);
        // The same contents read from a file.
        let dir = folder("fingerprint");
        let path = dir.join("e.csv");
        sample().write_csv(&path).unwrap();
        assert_eq!(fingerprint(Experiment::read_csv("e", &path).unwrap()), base);
        std::fs::remove_dir_all(&dir).unwrap();
        // One unit in the last place of one sample.
        let mut samples = sample().samples().to_vec();
        samples[2][0] = Some(f64::from_bits(3.0f64.to_bits() + 1));
        let ulp = Experiment::new("e", &["x", "der(x)"], sample().times().to_vec(), samples);
        assert_ne!(fingerprint(ulp.unwrap()), base);
        // Zero's sign does not count (equal experiments, equal fingerprints).
        let zero = |z: f64| Experiment::new("z", &["x"], vec![0.0], vec![vec![Some(z)]]).unwrap();
        assert_eq!(zero(0.0), zero(-0.0));
        assert_eq!(fingerprint(zero(0.0)), fingerprint(zero(-0.0)));
        // Every setting counts.
        let changed = [
            sample().with_parameter("w", 1.0),
            sample().with_init("x", 1.0),
            sample().starting_at(0.25),
            sample().ending_at(3.0),
            sample().weighted(&[1.0, 2.0]),
            sample().with_noise(&[1.0, 1.0]),
            Ok(sample().window(0.0, 1.0)),
        ];
        for e in changed {
            assert_ne!(fingerprint(e.unwrap()), base);
        }
    }
}
