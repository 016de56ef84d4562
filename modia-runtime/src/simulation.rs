//! The user's entry point in `f64`: set parameters and initial values by
//! name, simulate, read the result by name.
//!
//! ```
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     model Drag {
//!         param mass = 1.0, c = 0.5;
//!         var v(init = 10.0);
//!         equations { mass * der(v) = -c * v; }
//!     }
//! }
//!
//! let mut sim = Simulation::new(Drag);
//! sim.set("mass", 2.0)?.set_init("v", 1.5)?;
//! let sol = sim.simulate(0.0, 10.0, &Options::default().saveat_every(0.1))?;
//! assert!((sol["v"].last().unwrap() - 1.5 * (-2.5f64).exp()).abs() < 1e-6);
//! # Ok::<(), modia_runtime::SimError>(())
//! ```

use crate::ann::Scaling;
use crate::error::{SetupError, lookup};
use crate::sensitivity::{ProblemValues, SensitivityProblem};
use crate::{Model, Options, SimError, Slots, Solution, solve};
use std::ops::Range;

/// A model with its slots and the values a user set by name.
///
/// Parameter overrides are kept as `Option`s and resolved through
/// [`Model::resolve_parameters`], so a parameter whose default depends on
/// another (`b = 2 * a`) follows a changed `a` unless it was set itself.
/// The slot weights follow the physical parameters in the flat parameter
/// vector ([`Simulation::parameters`]), slot after slot.
#[derive(Debug, Clone)]
pub struct Simulation<M, S = ()> {
    model: M,
    slots: S,
    given: Vec<Option<f64>>,
    init: Vec<Option<f64>>,
    weights: Vec<f64>,
}

impl<M: Model> Simulation<M, ()> {
    /// A simulation of `model` with every slot evaluated by its physics.
    pub fn new(model: M) -> Self {
        Simulation {
            model,
            slots: (),
            given: vec![None; M::PARAMETERS.len()],
            init: vec![None; M::STATES.len()],
            weights: Vec::new(),
        }
    }
}

impl<M: Model, S: Slots> Simulation<M, S> {
    /// A simulation of `model` with the given slot implementations, starting
    /// from their initial weights. Fails if the set does not have one
    /// implementation per slot of the model, each with the slot's input and
    /// output counts.
    pub fn with_slots(model: M, slots: S) -> Result<Self, SimError> {
        check_slots(model.structure(), &slots)?;
        let weights = slots.initial_weights();
        Ok(Simulation {
            model,
            slots,
            given: vec![None; M::PARAMETERS.len()],
            init: vec![None; M::STATES.len()],
            weights,
        })
    }

    /// Names of the flat parameter vector: the physical parameters, then the
    /// slot weights (`fxz.layer1.weight[3,2]`, ...).
    pub fn parameter_names(&self) -> Vec<String> {
        let slot_names: Vec<&str> = self
            .model
            .structure()
            .slots
            .iter()
            .map(|s| s.name)
            .collect();
        M::PARAMETERS
            .iter()
            .map(|s| s.to_string())
            .chain(self.slots.weight_names(&slot_names))
            .collect()
    }

    /// Where the trained weights of slot `name` sit in the flat parameter
    /// vector, e.g. to differentiate with respect to all of them or to
    /// train them: every weight but the ones it sets rather than trains
    /// ([`Slot::fixed_weights`](crate::Slot::fixed_weights), the input map
    /// of a [`Prescaled`](crate::ann::Prescaled) network).
    pub fn slot_weights(&self, name: &str) -> Result<Range<usize>, SimError> {
        let (_, all, fixed) = self.slot_layout(name)?;
        Ok(all.start + fixed..all.end)
    }

    /// Sets the input map of slot `name`, a
    /// [`Prescaled`](crate::ann::Prescaled) network: the entries it sets
    /// rather than trains, `offset` then `scale`, one of each per input.
    pub fn set_prescaler(&mut self, name: &str, scaling: &Scaling) -> Result<&mut Self, SimError> {
        let (k, all, fixed) = self.slot_layout(name)?;
        let inputs = self.slots.shape(k).map_or(0, |s| s.inputs);
        if fixed != 2 * inputs || scaling.offset.len() != inputs {
            return Err(SetupError::NoInputMap {
                slot: name.to_string(),
                inputs: scaling.offset.len(),
            }
            .into());
        }
        let values = scaling.offset.iter().chain(&scaling.scale);
        for &v in values.clone() {
            finite("input map entry of slot", name, v)?;
        }
        let n = M::PARAMETERS.len();
        for (w, &v) in self.weights[all.start - n..].iter_mut().zip(values) {
            *w = v;
        }
        Ok(self)
    }

    /// Slot `name`'s index, where all its weights sit in the flat
    /// parameter vector, and how many of them (at the start) are fixed.
    pub(crate) fn slot_layout(&self, name: &str) -> Result<(usize, Range<usize>, usize), SimError> {
        let k = self.slot_index(name)?;
        let weights = |j: usize| self.slots.shape(j).map_or(0, |s| s.weights);
        let start = M::PARAMETERS.len() + (0..k).map(weights).sum::<usize>();
        let fixed = self.slots.shape(k).map_or(0, |s| s.fixed);
        Ok((k, start..start + weights(k), fixed))
    }

    /// The same simulation with every slot by its physics: the parameters
    /// and initial values set by name carry over.
    pub(crate) fn physics(&self) -> Simulation<M, ()>
    where
        M: Clone,
    {
        Simulation {
            model: self.model.clone(),
            slots: (),
            given: self.given.clone(),
            init: self.init.clone(),
            weights: Vec::new(),
        }
    }

    /// The index of slot `name`.
    fn slot_index(&self, name: &str) -> Result<usize, SimError> {
        let slots = self.model.structure().slots;
        slots
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| SimError::UnknownName {
                kind: "slot",
                name: name.to_string(),
                valid: slots.iter().map(|s| s.name).collect(),
            })
    }

    /// The slot weights, slot after slot.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Replaces all slot weights (e.g. with trained ones).
    pub fn set_weights(&mut self, weights: &[f64]) -> Result<&mut Self, SimError> {
        if weights.len() != self.weights.len() {
            return Err(SetupError::WeightCount {
                model: M::NAME,
                expected: self.weights.len(),
                given: weights.len(),
            }
            .into());
        }
        if let Some(i) = weights.iter().position(|w| !w.is_finite()) {
            let name = &self.parameter_names()[M::PARAMETERS.len() + i];
            finite("slot weight", name, weights[i])?;
        }
        self.weights.copy_from_slice(weights);
        Ok(self)
    }

    /// Sets parameter `name` (an entry of [`Model::PARAMETERS`]).
    pub fn set(&mut self, name: &str, value: f64) -> Result<&mut Self, SimError> {
        let i = lookup("parameter", M::PARAMETERS, name)?;
        finite("parameter", name, value)?;
        self.given[i] = Some(value);
        Ok(self)
    }

    /// Replaces every parameter override at once (`None`: the default).
    pub(crate) fn set_given(&mut self, given: Vec<Option<f64>>) {
        debug_assert_eq!(given.len(), self.given.len());
        self.given = given;
    }

    /// Sets the initial value of state `name`, overriding the model's `init`.
    pub fn set_init(&mut self, name: &str, value: f64) -> Result<&mut Self, SimError> {
        let i = lookup("state", M::STATES, name)?;
        finite("initial value of state", name, value)?;
        self.init[i] = Some(value);
        Ok(self)
    }

    /// Sets entry `i` of the flat parameter vector ([`Simulation::parameters`]):
    /// a physical parameter as [`Simulation::set`] does, or a slot weight
    /// (as a training step does). `i` must be in range and `value` finite.
    pub(crate) fn set_entry(&mut self, i: usize, value: f64) {
        let n = M::PARAMETERS.len();
        if i < n {
            self.given[i] = Some(value);
        } else {
            self.weights[i - n] = value;
        }
    }

    /// Forgets every value set by name.
    pub fn reset(&mut self) -> &mut Self {
        self.given.iter_mut().for_each(|g| *g = None);
        self.init.iter_mut().for_each(|g| *g = None);
        self
    }

    /// The flat parameter vector: the physical parameters with defaults
    /// resolved, then the slot weights.
    pub fn parameters(&self) -> Vec<f64> {
        let mut p = vec![0.0; M::PARAMETERS.len()];
        self.model.resolve_parameters(&self.given, &mut p);
        p.extend_from_slice(&self.weights);
        p
    }

    /// The initial state at the start time `t0`: the model's `init` values
    /// at the resolved parameters, with the values set by
    /// [`Simulation::set_init`], and the states that the initial equations
    /// determine solved for (from those values as guesses); an error if
    /// they cannot be solved.
    pub fn initial_state(&self, t0: f64) -> Result<Vec<f64>, SimError> {
        self.initial_state_at(t0, &self.parameters())
    }

    fn initial_state_at(&self, t0: f64, p: &[f64]) -> Result<Vec<f64>, SimError> {
        let mut x0 = vec![0.0; M::STATES.len()];
        self.model.initial_state(p, &mut x0);
        for (x, given) in x0.iter_mut().zip(&self.init) {
            if let Some(v) = given {
                *x = *v;
            }
        }
        crate::initial::solve_initial(&self.model, t0, p, &self.slots, &mut x0)
            .map_err(|source| SimError::Model { t: t0, source })?;
        Ok(x0)
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The slot implementations.
    pub fn slots(&self) -> &S {
        &self.slots
    }

    /// Simulates from `t0` to `t1` and observes every variable at the save points.
    ///
    /// The solution keeps clones of the model and slots (hence the bounds)
    /// to observe algebraic variables at any time ([`Solution::at`]).
    pub fn simulate(&self, t0: f64, t1: f64, opts: &Options) -> Result<Solution, SimError>
    where
        M: Clone + Send + Sync + 'static,
        S: Clone + Send + Sync + 'static,
    {
        let p = self.parameters();
        let x0 = self.initial_state_at(t0, &p)?;
        self.model
            .check_initial(t0, &x0, &p, &self.slots)
            .map_err(|source| SimError::Model { t: t0, source })?;
        let trajectory = solve(&self.model, &self.slots, &p, &x0, t0, t1, opts)?;
        Solution::new(self.model.clone(), self.slots.clone(), p, trajectory)
    }

    /// The sensitivity problem of this simulation from `t0` to `t1` at
    /// `opts`: gradients, trajectory sensitivities and Jacobians at the
    /// current parameters, slot weights and initial values set by name
    /// (see [`SensitivityProblem`]). It holds copies of the values, so
    /// later changes to the simulation need a new problem.
    pub fn problem(
        &self,
        t0: f64,
        t1: f64,
        opts: &Options,
    ) -> Result<SensitivityProblem<'_, M, S>, SimError> {
        let values = ProblemValues {
            p: self.parameters(),
            given: self.given.clone(),
            init: self.init.clone(),
        };
        SensitivityProblem::new(&self.model, &self.slots, values, t0, t1, opts)
    }
}

/// Checks that `slots` has one implementation of the right shape per slot.
fn check_slots<S: Slots>(structure: &crate::Structure, slots: &S) -> Result<(), SimError> {
    let expected = structure.slots.len();
    if let Some(n) = slots.len()
        && n != expected
    {
        return Err(SetupError::SlotCount { expected, given: n }.into());
    }
    for (k, info) in structure.slots.iter().enumerate() {
        if let Some(shape) = slots.shape(k)
            && (shape.inputs, shape.outputs) != (info.inputs.len(), info.outputs.len())
        {
            return Err(SetupError::SlotShape {
                slot: info.name,
                inputs: info.inputs,
                outputs: info.outputs,
                given_inputs: shape.inputs,
                given_outputs: shape.outputs,
            }
            .into());
        }
    }
    Ok(())
}

/// Checks that `value`, given for the `kind` `name`, is finite.
fn finite(kind: &'static str, name: &str, value: f64) -> Result<(), SimError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimError::NonFiniteInput {
            kind,
            name: name.to_string(),
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::OptionsError;
    use crate::test_models::Oscillator;

    #[test]
    fn parameters_by_name_with_dependent_defaults() {
        let mut sim = Simulation::new(Oscillator);
        assert_eq!(sim.parameters(), vec![1.0, 1.0]);
        sim.set("w", 3.0).unwrap();
        assert_eq!(sim.parameters(), vec![3.0, 9.0], "w2 = w² follows w");
        sim.set("w2", 4.0).unwrap();
        assert_eq!(sim.parameters(), vec![3.0, 4.0]);
        sim.set_init("v", 0.5).unwrap();
        assert_eq!(sim.initial_state(0.0).unwrap(), vec![1.0, 0.5]);
        sim.reset();
        assert_eq!(
            (sim.parameters(), sim.initial_state(0.0).unwrap()),
            (vec![1.0, 1.0], vec![1.0, 0.0])
        );
    }

    #[test]
    fn unknown_names_list_the_valid_ones() {
        let mut sim = Simulation::new(Oscillator);
        let e = sim.set("omega", 1.0).unwrap_err();
        assert_eq!(
            e,
            SimError::UnknownName {
                kind: "parameter",
                name: "omega".into(),
                valid: vec!["w", "w2"]
            }
        );
        assert_eq!(
            e.to_string(),
            "unknown parameter `omega`; valid parameter names: w, w2"
        );
        let e = sim.set_init("E", 1.0).unwrap_err();
        assert_eq!(
            e,
            SimError::UnknownName {
                kind: "state",
                name: "E".into(),
                valid: vec!["x", "v"]
            }
        );
        assert!(
            matches!(sim.set("w", f64::NAN), Err(SimError::NonFiniteInput { kind: "parameter", name, .. }) if name == "w")
        );
    }

    #[test]
    fn solution_by_name_with_observed_variables() {
        let mut sim = Simulation::new(Oscillator);
        sim.set("w", 2.0).unwrap().set_init("x", 0.5).unwrap();
        let opts = Options::default().rtol(1e-9).atol(1e-10).saveat_every(0.25);
        let sol = sim.simulate(0.0, 3.0, &opts).unwrap();
        assert_eq!(sol.names(), &["x", "v", "E", "der(x)", "der(v)"]);
        assert_eq!(sol.t().len(), 13);
        let energy = 0.5 * 4.0 * 0.25; // w2·x0² / 2
        for (k, &t) in sol.t().iter().enumerate() {
            let x = 0.5 * (2.0 * t).cos();
            assert!((sol["x"][k] - x).abs() < 1e-8, "x at {t}");
            assert!((sol["E"][k] - energy).abs() < 1e-8, "E at {t}");
            assert_eq!(sol["der(x)"][k], sol["v"][k]);
        }
        // Between save points: states from dense output, algebraic variables observed.
        for &t in &[0.1, 1.337, 2.9] {
            assert!((sol.at("x", t).unwrap() - 0.5 * (2.0 * t).cos()).abs() < 1e-8);
            assert!((sol.at("v", t).unwrap() + (2.0 * t).sin()).abs() < 1e-8);
            assert!((sol.at("E", t).unwrap() - energy).abs() < 1e-8);
            assert!((sol.at("der(v)", t).unwrap() + 4.0 * sol.at("x", t).unwrap()).abs() < 1e-12);
        }
        assert_eq!(sol.at("x", 3.0).unwrap(), sol.final_state()[0]);
        assert!(matches!(
            sol.at("x", 3.5),
            Err(SimError::OutOfSpan {
                t0: 0.0,
                t1: 3.0,
                ..
            })
        ));
        assert!(matches!(
            sol.at("y", 1.0),
            Err(SimError::UnknownName {
                kind: "variable",
                ..
            })
        ));
        assert!(sol.get("y").is_none());
        assert_eq!(sol.parameters(), &[2.0, 4.0]);
        assert!(sol.stats().accepted_steps > 10);
        assert!(format!("{sol:?}").contains("Oscillator"));
    }

    #[test]
    #[should_panic(
        expected = "unknown variable `q`; valid variable names: x, v, E, der(x), der(v)"
    )]
    fn indexing_an_unknown_name_panics_with_the_valid_names() {
        let sol = Simulation::new(Oscillator)
            .simulate(0.0, 1.0, &Options::default())
            .unwrap();
        let _ = &sol["q"];
    }

    #[test]
    fn without_dense_output_at_says_so() {
        let sol = Simulation::new(Oscillator)
            .simulate(0.0, 1.0, &Options::default().dense(false))
            .unwrap();
        assert!(sol.at("x", 0.5) == Err(SimError::Options(OptionsError::NoDenseOutput)));
        assert_eq!(sol.len(), sol.stats().accepted_steps + 1);
    }
}
