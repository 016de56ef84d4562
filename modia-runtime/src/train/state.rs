//! Reading an optimiser's checkpoint state ([`super::Optimizer::state`])
//! back, with messages that say which field does not fit.

use super::OptimizerError;
use serde_json::{Map, Value};

/// The fields of a state written by the optimiser `optimizer`, found to be
/// a JSON object that names it in its `"optimizer"` field.
pub(super) struct StateReader<'a> {
    optimizer: &'static str,
    fields: &'a Map<String, Value>,
}

impl<'a> StateReader<'a> {
    /// Checks that `state` is an object naming `optimizer`.
    pub(super) fn new(optimizer: &'static str, state: &'a Value) -> Result<Self, OptimizerError> {
        let Some(fields) = state.as_object() else {
            return Err(OptimizerError::State {
                optimizer,
                message: "it is not a JSON object".into(),
            });
        };
        let reader = StateReader { optimizer, fields };
        match fields.get("optimizer").and_then(Value::as_str) {
            Some(name) if name == optimizer => Ok(reader),
            Some(name) => Err(reader.error(format!("it is a state of {name}, not of {optimizer}"))),
            None => Err(reader.error("it names no optimizer (no \"optimizer\" field)".into())),
        }
    }

    /// An [`OptimizerError::State`] of this optimiser.
    pub(super) fn error(&self, message: String) -> OptimizerError {
        OptimizerError::State {
            optimizer: self.optimizer,
            message,
        }
    }

    /// The non-negative integer `field`.
    pub(super) fn count(&self, field: &str) -> Result<usize, OptimizerError> {
        self.fields
            .get(field)
            .and_then(Value::as_u64)
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| {
                self.error(format!(
                    "\"{field}\" is missing or not a non-negative integer"
                ))
            })
    }

    /// The array `field` of `n` numbers.
    pub(super) fn vector(&self, field: &str, n: usize) -> Result<Vec<f64>, OptimizerError> {
        let array = self.array(field)?;
        self.numbers(field, array, n)
    }

    /// The array `field` of arrays of `n` numbers each.
    pub(super) fn vectors(&self, field: &str, n: usize) -> Result<Vec<Vec<f64>>, OptimizerError> {
        self.array(field)?
            .iter()
            .enumerate()
            .map(|(i, v)| match v.as_array() {
                Some(a) => self.numbers(&format!("{field}[{i}]"), a, n),
                None => Err(self.error(format!("\"{field}\" entry {i} is not an array"))),
            })
            .collect()
    }

    fn array(&self, field: &str) -> Result<&'a Vec<Value>, OptimizerError> {
        self.fields
            .get(field)
            .and_then(Value::as_array)
            .ok_or_else(|| self.error(format!("\"{field}\" is missing or not an array")))
    }

    fn numbers(&self, field: &str, array: &[Value], n: usize) -> Result<Vec<f64>, OptimizerError> {
        if array.len() != n {
            return Err(self.error(format!(
                "\"{field}\" has {} entries for {n} parameters",
                array.len()
            )));
        }
        array
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_f64()
                    .ok_or_else(|| self.error(format!("\"{field}\" entry {i} is not a number")))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn refusal(state: Value, read: impl Fn(&StateReader) -> Result<(), OptimizerError>) -> String {
        StateReader::new("Adam", &state)
            .and_then(|r| read(&r))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_state_of_another_optimiser_or_form_is_refused_by_name() {
        let none = |_: &StateReader| Ok(());
        assert_eq!(
            refusal(json!([1, 2]), none),
            "cannot restore the Adam state: it is not a JSON object"
        );
        assert_eq!(
            refusal(json!({"steps": 1}), none),
            "cannot restore the Adam state: it names no optimizer (no \"optimizer\" field)"
        );
        assert_eq!(
            refusal(json!({"optimizer": "L-BFGS"}), none),
            "cannot restore the Adam state: it is a state of L-BFGS, not of Adam"
        );
    }

    #[test]
    fn fields_of_the_wrong_type_or_length_are_named() {
        let state = json!({"optimizer": "Adam", "steps": -1, "m": [1.0, null], "s": [[1.0], 2.0]});
        assert_eq!(
            refusal(state.clone(), |r| r.count("steps").map(drop)),
            "cannot restore the Adam state: \"steps\" is missing or not a non-negative integer"
        );
        assert_eq!(
            refusal(state.clone(), |r| r.vector("m", 3).map(drop)),
            "cannot restore the Adam state: \"m\" has 2 entries for 3 parameters"
        );
        assert_eq!(
            refusal(state.clone(), |r| r.vector("m", 2).map(drop)),
            "cannot restore the Adam state: \"m\" entry 1 is not a number"
        );
        assert_eq!(
            refusal(state.clone(), |r| r.vectors("s", 1).map(drop)),
            "cannot restore the Adam state: \"s\" entry 1 is not an array"
        );
        assert_eq!(
            refusal(state, |r| r.vector("v", 1).map(drop)),
            "cannot restore the Adam state: \"v\" is missing or not an array"
        );
        let good = json!({"optimizer": "Adam", "n": 2, "s": [[1.5, -2.0]]});
        let reader = StateReader::new("Adam", &good).unwrap();
        assert_eq!(reader.count("n").unwrap(), 2);
        assert_eq!(reader.vectors("s", 2).unwrap(), vec![vec![1.5, -2.0]]);
    }
}
