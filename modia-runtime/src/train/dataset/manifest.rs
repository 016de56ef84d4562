//! The JSON manifest of a dataset (see [`Dataset::read_manifest`]).
//!
//! The manifest is parsed in parts: the top level keeps the text of
//! `variables`, `experiments` and each experiment (serde_json's
//! `RawValue`, borrowed from the file's text), so that every part's
//! position in the file is known, both for serde_json's errors inside it
//! and for the errors found after parsing (a data file that cannot be
//! read, two experiments of one name, a noise given for some variables
//! only).

use super::error::out_of_range;
use super::{Dataset, DatasetError, Experiment, Location, NOISE, Rule, WEIGHT};
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde_json::value::RawValue;
use std::fmt;
use std::marker::PhantomData;
use std::path::Path;

/// The top level of a manifest.
#[derive(Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a manifest: an object with `experiments`"
)]
struct Manifest<'a> {
    /// The default start of every experiment's span.
    t0: Option<f64>,
    /// [`Variables`], as text.
    #[serde(borrow, default)]
    variables: Option<&'a RawValue>,
    /// A list of [`Entry`], as text.
    #[serde(borrow)]
    experiments: &'a RawValue,
}

/// The manifest's `variables`: per variable name, its weight and noise.
type Variables = Ordered<VariableEntry>;

/// One variable of the manifest's `variables`.
#[derive(Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a variable's settings: an object with `weight` or `noise`"
)]
struct VariableEntry {
    weight: Option<Checked<WeightRule>>,
    noise: Option<Checked<NoiseRule>>,
}

/// One experiment of the manifest.
#[derive(Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "an experiment: an object with `name` and `file`"
)]
struct Entry {
    name: String,
    file: String,
    #[serde(default)]
    parameters: Ordered<f64>,
    #[serde(default)]
    init: Ordered<f64>,
    t0: Option<f64>,
    t1: Option<f64>,
}

/// A number that must satisfy the rule `R`: refused where it is read, so
/// that serde_json's error has its position.
struct Checked<R>(f64, PhantomData<R>);

/// What a [`Checked`] number must be, and what it is called.
trait NamedRule {
    const NAME: &'static str;
    const RULE: Rule;
}

struct WeightRule;
impl NamedRule for WeightRule {
    const NAME: &'static str = "the weight";
    const RULE: Rule = WEIGHT;
}

struct NoiseRule;
impl NamedRule for NoiseRule {
    const NAME: &'static str = "the noise";
    const RULE: Rule = NOISE;
}

impl<'de, R: NamedRule> Deserialize<'de> for Checked<R> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = f64::deserialize(d)?;
        if (R::RULE.holds)(value) {
            Ok(Checked(value, PhantomData))
        } else {
            Err(de::Error::custom(out_of_range(
                R::NAME,
                value,
                R::RULE.text,
            )))
        }
    }
}

/// A JSON object read in the file's order; a key given twice is an error
/// (where a map would silently keep the last value).
struct Ordered<V>(Vec<(String, V)>);

impl<V> Default for Ordered<V> {
    fn default() -> Self {
        Ordered(Vec::new())
    }
}

impl<V> Ordered<V> {
    fn get(&self, key: &str) -> Option<&V> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }
}

impl<'de, V: Deserialize<'de>> Deserialize<'de> for Ordered<V> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Entries<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for Entries<V> {
            type Value = Ordered<V>;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("an object of names and values")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered<V>, A::Error> {
                let mut entries: Vec<(String, V)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if entries.iter().any(|(k, _)| *k == key) {
                        return Err(de::Error::custom(format!("`{key}` is given twice")));
                    }
                    let value = map.next_value()?;
                    entries.push((key, value));
                }
                Ok(Ordered(entries))
            }
        }
        d.deserialize_map(Entries(PhantomData))
    }
}

/// The manifest's text, to locate its parts.
struct Text<'a> {
    path: &'a Path,
    text: &'a str,
}

impl<'a> Text<'a> {
    /// The location of byte `offset` (1-based line and column).
    fn at_offset(&self, offset: usize) -> Location {
        let before = &self.text[..offset];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location::File {
            path: self.path.to_owned(),
            line: 1 + before.matches('\n').count(),
            column: offset - line_start + 1,
        }
    }

    /// Where the part `raw` (a slice of the text) starts.
    fn offset(&self, raw: &RawValue) -> usize {
        raw.get().as_ptr() as usize - self.text.as_ptr() as usize
    }

    /// The location of the part `raw`.
    fn at(&self, raw: &RawValue) -> Location {
        self.at_offset(self.offset(raw))
    }

    /// The part `raw` parsed as a `T`.
    fn parse<T: Deserialize<'a>>(&self, raw: &'a RawValue) -> Result<T, DatasetError> {
        serde_json::from_str(raw.get()).map_err(|e| self.json_error(&e, self.offset(raw)))
    }

    /// serde_json's error `e` in the part of the text that starts at byte
    /// `start`, located in the whole text.
    fn json_error(&self, e: &serde_json::Error, start: usize) -> DatasetError {
        let full = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
        let at = match self.at_offset(start) {
            Location::File { path, line, column } if e.line() <= 1 => Location::File {
                path,
                line,
                column: column - 1 + e.column(),
            },
            Location::File { path, line, .. } => Location::File {
                path,
                line: line + e.line() - 1,
                column: e.column(),
            },
            code => code,
        };
        DatasetError::Json { at, message }
    }
}

/// Reads the manifest `path` and the experiments it lists.
pub(super) fn read(path: &Path) -> Result<Dataset, DatasetError> {
    let text = std::fs::read_to_string(path).map_err(|source| DatasetError::Read {
        path: path.to_owned(),
        source,
    })?;
    let doc = Text { path, text: &text };
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| doc.json_error(&e, 0))?;
    let variables: Variables = match manifest.variables {
        Some(raw) => doc.parse(raw)?,
        None => Ordered::default(),
    };
    let entries: Vec<&RawValue> = doc.parse(manifest.experiments)?;
    if entries.is_empty() {
        return Err(DatasetError::NoExperiments {
            at: Some(doc.at(manifest.experiments)),
        });
    }
    let folder = path.parent().unwrap_or(Path::new(""));
    let experiments = entries
        .into_iter()
        .map(|raw| {
            let entry: Entry = doc.parse(raw)?;
            experiment(entry, doc.at(raw), folder, manifest.t0, &variables)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut measured: Vec<String> = Vec::new();
    for v in experiments.iter().flat_map(|e| &e.variables) {
        if !measured.contains(v) {
            measured.push(v.clone());
        }
    }
    if let (Some(raw), Some((name, _))) = (
        manifest.variables,
        variables.0.iter().find(|(v, _)| !measured.contains(v)),
    ) {
        return Err(DatasetError::Unmeasured {
            at: doc.at(raw),
            name: name.clone(),
            measured,
        });
    }
    Dataset::new(experiments)
}

/// The experiment of `entry` (at `at` in the manifest), its file relative
/// to `folder`.
fn experiment(
    entry: Entry,
    at: Location,
    folder: &Path,
    t0: Option<f64>,
    variables: &Variables,
) -> Result<Experiment, DatasetError> {
    let resolved = folder.join(&entry.file);
    let mut e = Experiment::read_csv(&entry.name, &resolved).map_err(|err| match err {
        DatasetError::Read { path, source } => DatasetError::DataFile {
            at: at.clone(),
            file: entry.file.clone(),
            resolved: path,
            source,
        },
        other => other,
    })?;
    e.origin.manifest = Some(at.clone());
    if let Some(t0) = entry.t0.or(t0) {
        e = e.starting_at(t0)?;
    }
    if let Some(t1) = entry.t1 {
        e = e.ending_at(t1)?;
    }
    for (name, value) in &entry.parameters.0 {
        e = e.with_parameter(name, *value)?;
    }
    for (name, value) in &entry.init.0 {
        e = e.with_init(name, *value)?;
    }
    let of = |v: &String| variables.get(v);
    let weights: Vec<f64> = e
        .variables
        .iter()
        .map(|v| of(v).and_then(|s| s.weight.as_ref()).map_or(1.0, |w| w.0))
        .collect();
    let noise: Vec<Option<f64>> = e
        .variables
        .iter()
        .map(|v| of(v).and_then(|s| s.noise.as_ref()).map(|n| n.0))
        .collect();
    e = e.weighted(&weights)?;
    let with = noise.iter().position(Option::is_some);
    let without = noise.iter().position(Option::is_none);
    match (with, without) {
        (Some(j), Some(k)) => Err(DatasetError::PartialNoise {
            at,
            experiment: entry.name,
            with: e.variables[j].clone(),
            without: e.variables[k].clone(),
        }),
        (Some(_), None) => e.with_noise(&noise.into_iter().flatten().collect::<Vec<_>>()),
        (None, _) => Ok(e),
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{file, folder, message};
    use super::*;
    use crate::test_models::Oscillator;

    const STEP: &str = "time,x,v\n0.5,1,\n1,0.5,-0.25\n";
    const RAMP: &str = "time, x\n0, 0\n2, 4\n\n";

    #[test]
    fn reads_two_experiments_with_overrides_and_defaults() {
        let dir = folder("manifest");
        std::fs::create_dir(dir.join("data")).unwrap();
        file(&dir, "data/step.csv", STEP);
        file(&dir, "ramp.csv", RAMP);
        let path = file(
            &dir,
            "m.json",
            r#"{
  "t0": -1.0,
  "variables": { "x": { "weight": 2.0 }, "v": { "weight": 0.5 } },
  "experiments": [
    { "name": "step", "file": "data/step.csv", "parameters": { "w2": 4.0, "w": 2.0 },
      "init": { "v": 0.1 }, "t1": 3.0 },
    { "name": "ramp", "file": "ramp.csv", "t0": 0.0 }
  ]
}"#,
        );
        let data = Dataset::read_manifest(&path).unwrap();
        data.check::<Oscillator>().unwrap();
        let [step, ramp] = data.experiments() else {
            panic!("two experiments")
        };
        let step_csv = Experiment::read_csv("step", &dir.join("data/step.csv")).unwrap();
        let want = step_csv
            .with_parameter("w2", 4.0)
            .and_then(|e| e.with_parameter("w", 2.0))
            .and_then(|e| e.with_init("v", 0.1))
            .and_then(|e| e.starting_at(-1.0))
            .and_then(|e| e.ending_at(3.0))
            .and_then(|e| e.weighted(&[2.0, 0.5]))
            .unwrap();
        assert_eq!(step, &want);
        assert_eq!(step.parameters()[0], ("w2".to_string(), 4.0));
        assert_eq!(step.source(), Some(dir.join("data/step.csv").as_path()));
        assert_eq!((ramp.t0(), ramp.t1()), (0.0, 2.0));
        assert_eq!(ramp.times(), [0.0, 2.0]);
        assert_eq!((ramp.weights(), ramp.noise()), (&[2.0][..], None));
        assert!(ramp.parameters().is_empty() && ramp.init().is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_noise_applies_to_every_experiment_measuring_the_variable() {
        let dir = folder("manifest-noise");
        file(&dir, "a.csv", "time,x\n1,2\n");
        file(&dir, "b.csv", "time,y,x\n1,2,3\n");
        let variables =
            r#""variables": { "x": { "noise": 0.5 }, "y": { "noise": 0.25, "weight": 0 } }"#;
        let path = file(
            &dir,
            "m.json",
            &format!(
                r#"{{ {variables}, "experiments": [{{ "name": "a", "file": "a.csv" }}, {{ "name": "b", "file": "b.csv" }}] }}"#
            ),
        );
        let data = Dataset::read_manifest(&path).unwrap();
        let [a, b] = data.experiments() else {
            panic!("two experiments")
        };
        assert_eq!(a.noise(), Some(&[0.5][..]));
        assert_eq!(b.noise(), Some(&[0.25, 0.5][..]));
        assert_eq!(b.weights(), [0.0, 1.0]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The error of the manifest `json` (with the files `step.csv`
    /// ([`STEP`]), `ramp.csv` ([`RAMP`]) and `empty.csv` (a header only)
    /// next to it), the folder written `DIR`.
    fn error_of(test: &str, json: &str) -> String {
        let dir = folder(test);
        file(&dir, "step.csv", STEP);
        file(&dir, "ramp.csv", RAMP);
        file(&dir, "empty.csv", "time,x\n");
        let err = Dataset::read_manifest(&file(&dir, "m.json", json)).unwrap_err();
        std::fs::remove_dir_all(&dir).unwrap();
        message(err, &dir)
    }

    #[test]
    fn errors_of_the_manifest_say_file_line_and_column() {
        let step = r#"{ "name": "step", "file": "step.csv" }"#;
        let cases = [
            (
                "{ \"experiments\": [],\n  \"weights\": 1 }".to_string(),
                "DIR/m.json:2:11: unknown field `weights`, expected one of `t0`, `variables`, `experiments`",
            ),
            (
                "{ \"t0\": 0.0 }".to_string(),
                "DIR/m.json:1:13: missing field `experiments`",
            ),
            (
                "{ \"experiments\": [\n  ] }".to_string(),
                "DIR/m.json:1:18: `experiments` is empty; list at least one",
            ),
            (
                "{ \"experiments\": [\n  { \"name\": \"step\", \"file\": \"step.csv\", \"t2\": 1 }\n] }"
                    .to_string(),
                "DIR/m.json:2:44: unknown field `t2`, expected one of `name`, `file`, `parameters`, `init`, `t0`, `t1`",
            ),
            (
                "{ \"experiments\": [\n  { \"name\": \"step\" }\n] }".to_string(),
                "DIR/m.json:2:20: missing field `file`",
            ),
            (
                "{ \"experiments\": [ 3 ] }".to_string(),
                "DIR/m.json:1:20: invalid type: integer `3`, expected an experiment: an object with `name` and `file`",
            ),
            (
                "{ \"experiments\": [\n  { \"name\": \"step\", \"file\": \"step.csv\",\n    \"parameters\": { \"w\": 1, \"w\": 2 } }\n] }".to_string(),
                "DIR/m.json:3:31: `w` is given twice",
            ),
            (
                "{ \"experiments\": [\n  { \"name\": \"step\" \"file\": \"step.csv\" }\n] }".to_string(),
                "DIR/m.json:2:20: expected `,` or `}`",
            ),
            (
                format!("{{ \"experiments\": [\n  {step},\n  {step}\n] }}"),
                "DIR/m.json:3:3: a second experiment named `step`; experiment names must be unique",
            ),
            (
                "{ \"experiments\": [\n  { \"name\": \"gone\", \"file\": \"data/gone.csv\" }\n] }".to_string(),
                "DIR/m.json:2:3: cannot read the data file `data/gone.csv` (DIR/data/gone.csv): NOT FOUND",
            ),
            (
                "{ \"experiments\": [ { \"name\": \"e\", \"file\": \"empty.csv\" } ] }".to_string(),
                "DIR/empty.csv:1:1: no samples",
            ),
            (
                format!("{{ \"t0\": 0.75, \"experiments\": [ {step} ] }}"),
                "DIR/step.csv:2:1: time 0.5 is outside the simulated span [0.75, 1]",
            ),
            (
                "{ \"experiments\": [ { \"name\": \"ramp\", \"file\": \"ramp.csv\", \"t1\": 1.5 } ] }".to_string(),
                "DIR/ramp.csv:3:1: time 2 is outside the simulated span [0, 1.5]",
            ),
            (
                format!("{{ \"variables\": {{ \"x\": {{ \"weight\": -1 }} }},\n \"experiments\": [ {step} ] }}"),
                "DIR/m.json:1:38: the weight is -1; it must be finite and >= 0",
            ),
            (
                format!("{{ \"variables\": {{ \"x\": {{ \"noise\": 0.0 }} }},\n \"experiments\": [ {step} ] }}"),
                "DIR/m.json:1:38: the noise is 0; it must be finite and > 0",
            ),
            (
                format!("{{ \"variables\": {{ \"x\": {{ \"noise\": 0.1 }} }},\n \"experiments\": [\n  {step} ] }}"),
                "DIR/m.json:3:3: experiment `step` measures `x` with a noise but `v` without; give every variable it measures a noise, or none",
            ),
            (
                format!("{{ \"variables\": {{ \"X\": {{ \"weight\": 2 }} }},\n \"experiments\": [ {step} ] }}"),
                "DIR/m.json:1:16: `variables` sets `X`, which no experiment measures (measured: x, v)",
            ),
        ];
        let wrong: Vec<String> = cases
            .iter()
            .enumerate()
            .map(|(k, (json, want))| (json, error_of(&format!("manifest-{k}"), json), want))
            .filter(|(_, got, want)| got != *want)
            .map(|(json, got, want)| format!("{json}\n  got  {got}\n  want {want}"))
            .collect();
        assert!(wrong.is_empty(), "{}", wrong.join("\n"));
    }

    #[test]
    fn a_manifest_that_cannot_be_read_is_an_error_with_the_reason() {
        let dir = folder("manifest-absent");
        let err = Dataset::read_manifest(&dir.join("m.json")).unwrap_err();
        assert_eq!(message(err, &dir), "DIR/m.json: cannot read: NOT FOUND");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn unknown_names_of_a_manifest_point_at_its_entry_and_the_csv_column() {
        let dir = folder("manifest-check");
        file(&dir, "step.csv", STEP);
        let json = "{ \"experiments\": [\n  { \"name\": \"step\", \"file\": \"step.csv\", \"init\": { \"E\": 1 } }\n] }";
        let data = Dataset::read_manifest(&file(&dir, "m.json", json)).unwrap();
        assert_eq!(
            message(data.check::<Oscillator>().unwrap_err(), &dir),
            "DIR/m.json:2:3: unknown state `E`; valid state names: x, v"
        );
        let json = "{ \"experiments\": [ { \"name\": \"step\", \"file\": \"step.csv\", \"parameters\": { \"k\": 1 } } ] }";
        let data = Dataset::read_manifest(&file(&dir, "m.json", json)).unwrap();
        assert_eq!(
            message(data.check::<Oscillator>().unwrap_err(), &dir),
            "DIR/m.json:1:20: unknown parameter `k`; valid parameter names: w, w2"
        );
        file(&dir, "step.csv", "time,x,\"w\"\n0,1,2\n");
        let json = "{ \"experiments\": [ { \"name\": \"step\", \"file\": \"step.csv\" } ] }";
        let data = Dataset::read_manifest(&file(&dir, "m.json", json)).unwrap();
        assert_eq!(
            message(data.check::<Oscillator>().unwrap_err(), &dir),
            "DIR/step.csv:1:3: unknown variable `w`; valid variable names: x, v, E, der(x), der(v)"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
