//! Saving and loading a simulation's flat parameter vector (physical
//! parameters and slot weights) as JSON, with the names of its entries and a
//! fingerprint of the model's structure, so that a file is only ever loaded
//! into the model and slot shapes it was saved from.

use crate::error::SetupError;
use crate::files::{FileError, write_atomic};
use crate::{Model, SimError, Simulation, Slots, Structure};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// A saved parameter vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedParameters {
    /// The model's name.
    pub model: String,
    /// Fingerprint of the model's structure and its slots' shapes (hex).
    pub fingerprint: String,
    /// One name per value: physical parameters, then slot weights.
    pub names: Vec<String>,
    /// The values.
    pub values: Vec<f64>,
}

/// A stable 64-bit FNV-1a hash of everything that decides what the
/// parameter vector means: states, parameters, variables, equations, slots
/// and the names of the slot weights.
fn fingerprint(name: &str, structure: &Structure, parameter_names: &[String]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |s: &str| {
        for b in s.bytes().chain([0xff]) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    feed(name);
    structure.states.iter().for_each(|s| feed(s));
    structure.equations.iter().for_each(|e| feed(e.text));
    for slot in structure.slots {
        feed(slot.name);
        slot.inputs.iter().chain(slot.outputs).for_each(|s| feed(s));
    }
    parameter_names.iter().for_each(|s| feed(s));
    format!("{h:016x}")
}

impl<M: Model, S: Slots> Simulation<M, S> {
    /// The current parameter vector with names and fingerprint.
    pub fn save_parameters(&self) -> SavedParameters {
        let names = self.parameter_names();
        SavedParameters {
            model: M::NAME.to_owned(),
            fingerprint: fingerprint(M::NAME, self.model().structure(), &names),
            names,
            values: self.parameters(),
        }
    }

    /// The current parameter vector as pretty JSON.
    pub fn save_parameters_json(&self) -> String {
        serde_json::to_string_pretty(&self.save_parameters()).expect("parameters serialize")
    }

    /// Writes [`Simulation::save_parameters_json`] to the file `path`,
    /// atomically ([`write_atomic`]): if the write fails, no partial file
    /// is left and the error names `path`.
    pub fn save_parameters_file(&self, path: &Path) -> Result<(), FileError> {
        let json = self.save_parameters_json();
        write_atomic(path, |w| w.write_all(json.as_bytes()))
    }

    /// Sets every physical parameter and slot weight from `saved`, which must
    /// come from the same model with the same slot shapes; otherwise the
    /// error says what differs. Parameters whose saved values their
    /// defaults give are left to follow their defaults (a component's
    /// parameter bound to the model's keeps following it).
    pub fn load_parameters(&mut self, saved: &SavedParameters) -> Result<&mut Self, SimError> {
        let names = self.parameter_names();
        if saved.model != M::NAME {
            return Err(SetupError::SavedModel {
                saved: saved.model.clone(),
                model: M::NAME,
            }
            .into());
        }
        if saved.names.len() != names.len() || saved.values.len() != names.len() {
            return Err(SetupError::SavedLength {
                model: M::NAME,
                given: saved.values.len(),
                parameters: M::PARAMETERS.len(),
                weights: names.len() - M::PARAMETERS.len(),
            }
            .into());
        }
        if let Some(i) = (0..names.len()).find(|&i| saved.names[i] != names[i]) {
            return Err(SetupError::SavedName {
                index: i,
                saved: saved.names[i].clone(),
                model: names[i].clone(),
            }
            .into());
        }
        if saved.fingerprint != fingerprint(M::NAME, self.model().structure(), &names) {
            return Err(SetupError::SavedStructure { model: M::NAME }.into());
        }
        let n = M::PARAMETERS.len();
        let values = &saved.values[..n];
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(SimError::NonFiniteInput {
                kind: "parameter",
                name: M::PARAMETERS[i].to_owned(),
                value: values[i],
            });
        }
        // An entry whose saved value is what its default gives from the
        // others is left to follow them, so that a parameter bound to
        // another (`load.m = m` in a component) still follows it after
        // loading. The first entry (in the model's order, outer before
        // inner) that its default does not reproduce is set, then the
        // rest is resolved again.
        let mut given = vec![None; n];
        let mut p = vec![0.0; n];
        loop {
            self.model().resolve_parameters(&given, &mut p);
            match (0..n).find(|&i| p[i].to_bits() != values[i].to_bits()) {
                Some(i) => given[i] = Some(values[i]),
                None => break,
            }
        }
        self.set_given(given);
        self.set_weights(&saved.values[n..])
    }

    /// [`Simulation::load_parameters`] from JSON text.
    pub fn load_parameters_json(&mut self, json: &str) -> Result<&mut Self, SimError> {
        let saved: SavedParameters =
            serde_json::from_str(json).map_err(|e| SetupError::NotSavedParameters {
                reason: e.to_string(),
            })?;
        self.load_parameters(&saved)
    }
}

#[cfg(test)]
mod tests {
    use crate::Simulation;
    use crate::test_models::Robertson;

    #[test]
    fn a_saved_parameter_file_loads_back_bitwise() {
        let mut sim = Simulation::new(Robertson);
        // Values that serde_json's default (not correctly rounded) float
        // parser reads back one unit in the last place off.
        let values = [
            4595885324218749260,
            4581718800676612000,
            4592692879465440663,
        ]
        .map(f64::from_bits);
        for (name, value) in ["k1", "k2", "k3"].iter().zip(values) {
            sim.set(name, value).unwrap();
        }
        let dir = std::env::temp_dir().join(format!("modia-parameters-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("robertson.json");
        sim.save_parameters_file(&path).unwrap();
        let mut other = Simulation::new(Robertson);
        other
            .load_parameters_json(&std::fs::read_to_string(&path).unwrap())
            .unwrap();
        let bits = |s: &Simulation<Robertson>| -> Vec<u64> {
            s.parameters().iter().map(|v| v.to_bits()).collect()
        };
        assert_eq!(bits(&other), bits(&sim));
        // A folder that does not exist: the error names the file.
        let missing = dir.join("no-such-folder").join("p.json");
        let err = sim.save_parameters_file(&missing).unwrap_err();
        assert_eq!(err.path, missing);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_loaded_parameter_bound_to_another_still_follows_it() {
        use crate::test_models::Oscillator;
        // w2's default is w * w.
        let w2 = |s: &Simulation<Oscillator>| s.parameters()[1];
        let mut sim = Simulation::new(Oscillator);
        sim.set("w", 2.0).unwrap();
        let mut other = Simulation::new(Oscillator);
        other.load_parameters(&sim.save_parameters()).unwrap();
        assert_eq!(other.parameters(), sim.parameters());
        other.set("w", 3.0).unwrap();
        assert_eq!(w2(&other), 9.0);
        // A value its default does not give stays set.
        sim.set("w2", 5.0).unwrap();
        let mut other = Simulation::new(Oscillator);
        other.load_parameters(&sim.save_parameters()).unwrap();
        other.set("w", 3.0).unwrap();
        assert_eq!(w2(&other), 5.0);
    }
}
