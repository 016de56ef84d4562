//! What a gradient is taken with respect to: [`Wrt`] names parameters (by
//! name or by range of the flat parameter vector) and initial values of
//! states, and resolves them into [`Direction`]s for a model.

use crate::error::{RequestError, lookup};
use crate::{Model, SimError};
use std::collections::HashSet;
use std::ops::Range;

/// One direction of differentiation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Entry `i` of the flat parameter vector.
    Param(usize),
    /// The initial value of state `i`.
    Init(usize),
}

#[derive(Debug, Clone, PartialEq)]
enum Item {
    Params(Vec<String>),
    ParamRange(Range<usize>),
    AllParams,
    Init(Vec<String>),
    AllInit,
}

/// What to differentiate with respect to: a combination of parameters and
/// initial values.
///
/// Combine with [`Wrt::and`]. The directions are resolved in the order they
/// were named; an entry named twice is kept once (at its first place). The
/// gradient is ordered as [`Gradient::directions`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wrt {
    items: Vec<Item>,
}

impl Wrt {
    /// Parameters by name (entries of [`Model::PARAMETERS`]).
    pub fn params(names: &[&str]) -> Self {
        Wrt {
            items: vec![Item::Params(names.iter().map(|s| s.to_string()).collect())],
        }
    }

    /// Entries `range` of the flat parameter vector (slot weights included,
    /// which follow the physical parameters).
    pub fn param_range(range: Range<usize>) -> Self {
        Wrt {
            items: vec![Item::ParamRange(range)],
        }
    }

    /// Every entry of the flat parameter vector as passed.
    pub fn all_params() -> Self {
        Wrt {
            items: vec![Item::AllParams],
        }
    }

    /// Initial values of states by name (entries of [`Model::STATES`]).
    pub fn init(names: &[&str]) -> Self {
        Wrt {
            items: vec![Item::Init(names.iter().map(|s| s.to_string()).collect())],
        }
    }

    /// Every initial value.
    pub fn all_init() -> Self {
        Wrt {
            items: vec![Item::AllInit],
        }
    }

    /// These directions, then those of `other`.
    pub fn and(mut self, other: Wrt) -> Self {
        self.items.extend(other.items);
        self
    }

    /// The directions for model `M` with a flat parameter vector of
    /// `n_params` entries.
    pub fn resolve<M: Model>(&self, n_params: usize) -> Result<Vec<Direction>, SimError> {
        let mut out: Vec<Direction> = Vec::new();
        // A set beside the list: a network's hundreds of weights are
        // resolved in linear time (the list alone made it quadratic).
        let mut seen = HashSet::new();
        let mut push = |d: Direction| {
            if seen.insert(d) {
                out.push(d);
            }
        };
        for item in &self.items {
            match item {
                Item::Params(names) => {
                    for n in names {
                        push(Direction::Param(lookup("parameter", M::PARAMETERS, n)?));
                    }
                }
                Item::ParamRange(r) => {
                    if r.start > r.end || r.end > n_params {
                        return Err(RequestError::ParameterRange {
                            start: r.start,
                            end: r.end,
                            parameters: n_params,
                        }
                        .into());
                    }
                    r.clone().for_each(|i| push(Direction::Param(i)));
                }
                Item::AllParams => (0..n_params).for_each(|i| push(Direction::Param(i))),
                Item::Init(names) => {
                    for n in names {
                        push(Direction::Init(lookup("state", M::STATES, n)?));
                    }
                }
                Item::AllInit => (0..M::STATES.len()).for_each(|i| push(Direction::Init(i))),
            }
        }
        Ok(out)
    }
}

/// A direction for a message: "parameter `m`" or "the initial value of `x`".
pub(crate) fn describe<M: Model>(d: Direction) -> String {
    match d {
        Direction::Param(i) => match M::PARAMETERS.get(i) {
            Some(n) => format!("parameter `{n}`"),
            None => format!("parameter entry {i}"),
        },
        Direction::Init(i) => format!("the initial value of `{}`", M::STATES[i]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::Oscillator;

    #[test]
    fn directions_are_resolved_in_order_once_each() {
        let d = Wrt::init(&["v"])
            .and(Wrt::all_params())
            .and(Wrt::params(&["w2"]))
            .and(Wrt::all_init())
            .resolve::<Oscillator>(3)
            .unwrap();
        use Direction::{Init, Param};
        assert_eq!(d, vec![Init(1), Param(0), Param(1), Param(2), Init(0)]);
        let e = Wrt::param_range(1..4).resolve::<Oscillator>(3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid sensitivity request: parameter range 1..4 is outside the 3 parameters"
        );
        assert_eq!(describe::<Oscillator>(Param(2)), "parameter entry 2");
        assert_eq!(describe::<Oscillator>(Init(1)), "the initial value of `v`");
    }
}
