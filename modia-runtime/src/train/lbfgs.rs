//! L-BFGS with a More–Thuente line search, for parameter estimation (a
//! handful of parameters, a smooth objective): argmin's solver driven one
//! iteration per [`Optimizer::step`].
//!
//! Each step hands argmin a fresh iteration state holding the given `x`,
//! value and gradient, and the iteration count; what argmin's L-BFGS keeps
//! between iterations is its history of steps `s` and gradient changes `y`
//! (in the solver) and that count, which is all a checkpoint needs.

use super::optimizer::{check_finite, check_lengths};
use super::state::StateReader;
use super::{Evaluate, Optimizer, OptimizerError, StepError, StepOutcome};
use crate::error::num;
use argmin::core::{
    CostFunction, Error as ArgminError, Gradient, IterState, KV, LineSearch, Problem, Solver,
    State, TerminationStatus,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::{Value, json};
use std::cell::{Cell, RefCell};
use std::fmt;

/// [`Optimizer::name`] of L-BFGS.
const NAME: &str = "L-BFGS";

type Point = Vec<f64>;
type Iterate = IterState<Point, Point, (), (), (), f64>;
type Argmin = LBFGS<MoreThuente, Point, Point, f64>;

/// The limited-memory BFGS quasi-Newton method (Nocedal 1980) with the
/// More–Thuente line search, both argmin's.
///
/// Each [`Optimizer::step`] is one L-BFGS iteration: a direction from the
/// last `m` steps and gradient changes, then a line search along it that
/// calls `evaluate` until the strong Wolfe conditions hold (at most
/// [`Lbfgs::max_evaluations`] times). It reports [`StepOutcome::Converged`]
/// when the gradient's 2-norm is below the gradient tolerance, when the
/// objective changed by less than the cost tolerance, or when the line
/// search found no decrease (then `x` is unchanged).
///
/// A failure of the objective, or a value or gradient that is not finite at
/// a point of the line search, fails the step and leaves `x` and the
/// history unchanged.
///
/// The settings are for a fresh optimiser: each builder method starts it
/// afresh, without history.
///
/// ```
/// use modia_runtime::train::{Lbfgs, Optimizer, StepOutcome};
/// use std::convert::Infallible;
///
/// // f = (x0 − 1)² + 10 (x1 + 2)².
/// let mut f = |x: &[f64]| -> Result<(f64, Vec<f64>), Infallible> {
///     let (a, b) = (x[0] - 1.0, x[1] + 2.0);
///     Ok((a * a + 10.0 * b * b, vec![2.0 * a, 20.0 * b]))
/// };
/// let mut lbfgs = Lbfgs::new();
/// lbfgs.check_settings()?;
/// let mut x = vec![0.0, 0.0];
/// for _ in 0..50 {
///     let (value, gradient) = f(&x).unwrap();
///     if lbfgs.step(&mut x, value, &gradient, &mut f)? == StepOutcome::Converged {
///         break;
///     }
/// }
/// assert!((x[0] - 1.0).abs() < 1e-8 && (x[1] + 2.0).abs() < 1e-8);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct Lbfgs {
    history: usize,
    tolerance_gradient: f64,
    tolerance_cost: f64,
    max_evaluations: usize,
    run: Option<Run>,
}

/// What a started L-BFGS keeps between steps.
#[derive(Clone)]
struct Run {
    /// argmin's solver with its history.
    solver: Argmin,
    /// Number of parameters, fixed by the first step.
    parameters: usize,
    /// Iterations taken (argmin drops the oldest history pair from the
    /// `m`-th on).
    iterations: usize,
}

impl Default for Lbfgs {
    fn default() -> Self {
        Lbfgs::new()
    }
}

impl fmt::Debug for Lbfgs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Lbfgs")
            .field("history", &self.history)
            .field("tolerance_gradient", &self.tolerance_gradient)
            .field("tolerance_cost", &self.tolerance_cost)
            .field("max_evaluations", &self.max_evaluations)
            .field("iterations", &self.iterations())
            .finish()
    }
}

impl Lbfgs {
    /// L-BFGS with argmin's defaults: a history of m = 10 pairs, gradient
    /// tolerance √ε ≈ 1.5e-8, cost tolerance ε ≈ 2.2e-16; and at most 20
    /// evaluations per line search (MINPACK's `maxfev` for More–Thuente).
    pub fn new() -> Lbfgs {
        Lbfgs {
            history: 10,
            tolerance_gradient: f64::EPSILON.sqrt(),
            tolerance_cost: f64::EPSILON,
            max_evaluations: 20,
            run: None,
        }
    }

    /// The same, afresh, with a history of `m` step and gradient-change
    /// pairs.
    pub fn history(self, m: usize) -> Lbfgs {
        Lbfgs {
            history: m,
            run: None,
            ..self
        }
    }

    /// The same, afresh, converged once the gradient's 2-norm is below
    /// `tolerance`.
    pub fn tolerance_gradient(self, tolerance: f64) -> Lbfgs {
        Lbfgs {
            tolerance_gradient: tolerance,
            run: None,
            ..self
        }
    }

    /// The same, afresh, converged once a step changes the objective by
    /// less than `tolerance` (absolute).
    pub fn tolerance_cost(self, tolerance: f64) -> Lbfgs {
        Lbfgs {
            tolerance_cost: tolerance,
            run: None,
            ..self
        }
    }

    /// The same, afresh, with at most `n` evaluations of the objective per
    /// line search; a search that needs more finds no decrease.
    pub fn max_evaluations(self, n: usize) -> Lbfgs {
        Lbfgs {
            max_evaluations: n,
            run: None,
            ..self
        }
    }

    /// The number of iterations taken.
    pub fn iterations(&self) -> usize {
        self.run.as_ref().map_or(0, |r| r.iterations)
    }

    /// argmin's solver with these settings and no history.
    fn solver(&self) -> Result<Argmin, OptimizerError> {
        LBFGS::new(MoreThuente::default(), self.history)
            .with_tolerance_grad(self.tolerance_gradient)
            .and_then(|s| s.with_tolerance_cost(self.tolerance_cost))
            .map_err(|e| OptimizerError::Settings {
                optimizer: NAME,
                message: e.to_string(),
            })
    }
}

impl Optimizer for Lbfgs {
    fn name(&self) -> &'static str {
        NAME
    }

    /// A history of at least one pair, tolerances finite and not negative,
    /// at least one evaluation per line search.
    fn check_settings(&self) -> Result<(), OptimizerError> {
        let refuse = |message| {
            Err(OptimizerError::Settings {
                optimizer: NAME,
                message,
            })
        };
        for (name, n) in [
            ("history size m", self.history),
            ("line search's evaluation limit", self.max_evaluations),
        ] {
            if n == 0 {
                return refuse(format!("the {name} is 0; it must be at least 1"));
            }
        }
        for (name, t) in [
            ("gradient tolerance", self.tolerance_gradient),
            ("cost tolerance", self.tolerance_cost),
        ] {
            if !(t.is_finite() && t >= 0.0) {
                return refuse(format!(
                    "the {name} is {}; it must be finite and not negative",
                    num(t)
                ));
            }
        }
        Ok(())
    }

    fn step<E>(
        &mut self,
        x: &mut [f64],
        value: f64,
        gradient: &[f64],
        evaluate: &mut Evaluate<'_, E>,
    ) -> Result<StepOutcome, StepError<E>> {
        self.check_settings().map_err(StepError::Optimizer)?;
        let step = self.iterations() + 1;
        let expected = self.run.as_ref().map_or(x.len(), |r| r.parameters);
        check_inputs(step, expected, x, value, gradient).map_err(StepError::Optimizer)?;
        // The step runs on a copy, taken up only if it succeeds.
        let mut run = match &self.run {
            Some(run) => run.clone(),
            None => Run {
                solver: self.solver().map_err(StepError::Optimizer)?,
                parameters: x.len(),
                iterations: 0,
            },
        };
        let mut state = Iterate::new()
            .param(x.to_vec())
            .gradient(gradient.to_vec())
            .cost(value);
        state.iter = run.iterations as u64;
        // `init` of argmin's L-BFGS only fills in a missing cost and
        // gradient, given here, so it is not called.
        if converged::<E>(&mut run.solver, &state) {
            return Ok(StepOutcome::Converged);
        }
        let shared = Shared {
            evaluate: RefCell::new(evaluate),
            failure: RefCell::new(None),
            last: RefCell::new(None),
            evaluations: Cell::new(0),
            budget: self.max_evaluations,
            step,
            parameters: x.len(),
        };
        let result = run
            .solver
            .next_iter(&mut Problem::new(Objective(&shared)), state);
        if let Some(failure) = shared.failure.into_inner() {
            return Err(failure);
        }
        let (state, _) = result.map_err(|e| {
            StepError::Optimizer(OptimizerError::Solver {
                optimizer: NAME,
                step,
                message: e.to_string(),
            })
        })?;
        // A terminated state is a failed line search (argmin's L-BFGS ends
        // with it instead of an error).
        let reached = match state.get_param() {
            Some(p) if !state.terminated() && state.get_cost() < value => p,
            _ => return Ok(StepOutcome::Converged),
        };
        x.copy_from_slice(reached);
        run.iterations += 1;
        let done = converged::<E>(&mut run.solver, &state);
        self.run = Some(run);
        Ok(if done {
            StepOutcome::Converged
        } else {
            StepOutcome::Moved
        })
    }

    /// `{"optimizer": "L-BFGS", "iterations", "parameters", "s", "y"}`: the
    /// iteration count and argmin's history of steps `s` and gradient
    /// changes `y`, oldest first, exact in JSON.
    fn state(&self) -> Value {
        let (iterations, parameters, mut solver) = match &self.run {
            None => (0, 0, json!({"s": [], "y": []})),
            // A history of finite vectors always serialises.
            Some(run) => (
                run.iterations,
                run.parameters,
                serde_json::to_value(&run.solver).unwrap_or_default(),
            ),
        };
        json!({
            "optimizer": NAME,
            "iterations": iterations,
            "parameters": parameters,
            "s": solver["s"].take(),
            "y": solver["y"].take(),
        })
    }

    /// Takes up the history and the iteration count of `state` with this
    /// optimiser's settings; the history must fit in its size m.
    fn restore(&mut self, state: &Value) -> Result<(), OptimizerError> {
        let reader = StateReader::new(NAME, state)?;
        let iterations = reader.count("iterations")?;
        let n = reader.count("parameters")?;
        let s = reader.vectors("s", n)?;
        let y = reader.vectors("y", n)?;
        if s.len() != y.len() {
            return Err(reader.error(format!(
                "it has {} steps \"s\" but {} gradient changes \"y\"",
                s.len(),
                y.len()
            )));
        }
        if s.len() > self.history || s.len() > iterations {
            return Err(reader.error(format!(
                "its history of {} pairs does not fit {iterations} iterations and the history size m = {}",
                s.len(),
                self.history
            )));
        }
        if iterations == 0 {
            if n != 0 {
                return Err(reader.error(format!("it has {n} parameters but no iterations")));
            }
            self.run = None;
            return Ok(());
        }
        let mut fresh = serde_json::to_value(self.solver()?)
            .map_err(|e| reader.error(format!("argmin's L-BFGS did not serialise: {e}")))?;
        let Some(fields) = fresh.as_object_mut() else {
            return Err(reader.error("argmin's L-BFGS did not serialise to an object".into()));
        };
        fields.insert("s".into(), json!(s));
        fields.insert("y".into(), json!(y));
        let solver = serde_json::from_value(fresh)
            .map_err(|e| reader.error(format!("argmin's L-BFGS does not take it: {e}")))?;
        self.run = Some(Run {
            solver,
            parameters: n,
            iterations,
        });
        Ok(())
    }
}

/// Lengths and finiteness of a step's inputs.
fn check_inputs(
    step: usize,
    expected: usize,
    x: &[f64],
    value: f64,
    gradient: &[f64],
) -> Result<(), OptimizerError> {
    check_lengths(NAME, step, expected, x, gradient)?;
    check_finite(NAME, step, "gradient entry", gradient)?;
    check_finite(NAME, step, "parameter", x)?;
    check_value(step, "objective value", value)
}

/// An objective value that is not finite, as [`OptimizerError::NonFinite`].
fn check_value(step: usize, what: &'static str, value: f64) -> Result<(), OptimizerError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(OptimizerError::NonFinite {
            optimizer: NAME,
            step,
            what,
            index: None,
            value,
        })
    }
}

/// Whether argmin's L-BFGS considers `state` converged (gradient or cost
/// tolerance).
fn converged<E>(solver: &mut Argmin, state: &Iterate) -> bool {
    <Argmin as Solver<Objective<'_, '_, E>, Iterate>>::terminate(solver, state).terminated()
}

/// What the objective seen by argmin shares with [`Lbfgs::step`]: outlives
/// the objective, which argmin drops when a line search fails.
struct Shared<'e, E> {
    evaluate: RefCell<&'e mut Evaluate<'e, E>>,
    /// Why the step failed, if it did.
    failure: RefCell<Option<StepError<E>>>,
    /// The last point evaluated, its value and gradient: argmin asks for
    /// the cost and the gradient of a point separately.
    last: RefCell<Option<(Point, f64, Point)>>,
    /// Evaluations so far, at most `budget`.
    evaluations: Cell<usize>,
    budget: usize,
    step: usize,
    parameters: usize,
}

impl<E> Shared<'_, E> {
    /// Value and gradient at `p`, evaluated once per point; a failure is
    /// kept and ends argmin's iteration with an error.
    fn at(&self, p: &Point) -> Result<(f64, Point), ArgminError> {
        if let Some((q, v, g)) = &*self.last.borrow()
            && q == p
        {
            return Ok((*v, g.clone()));
        }
        let stop = || Err(ArgminError::msg("the step was abandoned"));
        if self.failure.borrow().is_some() || self.evaluations.get() >= self.budget {
            return stop();
        }
        self.evaluations.set(self.evaluations.get() + 1);
        let result = (*self.evaluate.borrow_mut())(p);
        let failure = match result {
            Err(e) => StepError::Objective(e),
            Ok((v, g)) => match self.check(p, v, &g) {
                Ok(()) => {
                    *self.last.borrow_mut() = Some((p.clone(), v, g.clone()));
                    return Ok((v, g));
                }
                Err(e) => StepError::Optimizer(e),
            },
        };
        *self.failure.borrow_mut() = Some(failure);
        stop()
    }

    /// An evaluation of the line search: a gradient of the right length,
    /// finite value and gradient.
    fn check(&self, p: &[f64], value: f64, gradient: &[f64]) -> Result<(), OptimizerError> {
        check_lengths(NAME, self.step, self.parameters, p, gradient)?;
        check_value(self.step, "objective value at a line-search point", value)?;
        check_finite(
            NAME,
            self.step,
            "gradient entry at a line-search point",
            gradient,
        )
    }
}

/// The objective as argmin sees it.
struct Objective<'s, 'e, E>(&'s Shared<'e, E>);

impl<E> CostFunction for Objective<'_, '_, E> {
    type Param = Point;
    type Output = f64;

    fn cost(&self, p: &Point) -> Result<f64, ArgminError> {
        self.0.at(p).map(|(v, _)| v)
    }
}

impl<E> Gradient for Objective<'_, '_, E> {
    type Param = Point;
    type Gradient = Point;

    fn gradient(&self, p: &Point) -> Result<Point, ArgminError> {
        self.0.at(p).map(|(_, g)| g)
    }
}

/// argmin's More–Thuente line search with its default settings, serialised
/// as nothing: between L-BFGS iterations it holds no state (L-BFGS sets
/// its direction and runs a copy each time), and its own serialisation has
/// infinite and NaN fields, which JSON cannot hold.
#[derive(Clone, Default)]
struct MoreThuente(MoreThuenteLineSearch<Point, Point, f64>);

impl Serialize for MoreThuente {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_unit()
    }
}

impl<'de> Deserialize<'de> for MoreThuente {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        <()>::deserialize(deserializer).map(|()| MoreThuente::default())
    }
}

impl LineSearch<Point, f64> for MoreThuente {
    fn search_direction(&mut self, direction: Point) {
        self.0.search_direction(direction);
    }

    fn initial_step_length(&mut self, alpha: f64) -> Result<(), ArgminError> {
        self.0.initial_step_length(alpha)
    }
}

impl<O> Solver<O, Iterate> for MoreThuente
where
    MoreThuenteLineSearch<Point, Point, f64>: Solver<O, Iterate>,
{
    fn name(&self) -> &str {
        Solver::<O, Iterate>::name(&self.0)
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: Iterate,
    ) -> Result<(Iterate, Option<KV>), ArgminError> {
        self.0.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: Iterate,
    ) -> Result<(Iterate, Option<KV>), ArgminError> {
        self.0.next_iter(problem, state)
    }

    fn terminate(&mut self, state: &Iterate) -> TerminationStatus {
        self.0.terminate(state)
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_problems::{
        CENTRE, assert_resumes_bit_identically, quadratic, rosenbrock, run,
    };
    use super::*;
    use crate::train::Adam;
    use std::convert::Infallible;

    #[test]
    fn minimises_the_rosenbrock_function() {
        let mut x = [-1.2, 1.0];
        let (steps, progress) = run(&mut Lbfgs::new(), &mut x, rosenbrock, 100);
        assert_eq!(progress, StepOutcome::Converged);
        assert!(steps < 100, "{steps} steps");
        assert!(
            (x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6,
            "{x:?} after {steps} steps"
        );
    }

    #[test]
    fn minimises_an_ill_conditioned_quadratic() {
        let mut x = [0.0; 5];
        let (steps, progress) = run(&mut Lbfgs::new(), &mut x, quadratic, 100);
        assert_eq!(progress, StepOutcome::Converged);
        for (x, c) in x.iter().zip(CENTRE) {
            assert!((x - c).abs() < 1e-8, "{x} vs {c} after {steps} steps");
        }
    }

    #[test]
    fn a_restored_state_continues_bit_identically() {
        assert_resumes_bit_identically(Lbfgs::new, rosenbrock, &[-1.2, 1.0]);
        // A history of 3 is full after 3 steps: restored, it drops its
        // oldest pair as the original does.
        assert_resumes_bit_identically(|| Lbfgs::new().history(3), quadratic, &[0.0; 5]);
    }

    #[test]
    fn a_state_that_does_not_fit_is_refused_and_changes_nothing() {
        let mut lbfgs = Lbfgs::new().history(3);
        let mut x = [-1.2, 1.0];
        run(&mut lbfgs, &mut x, rosenbrock, 7);
        let saved = lbfgs.state();
        let refused = |lbfgs: &mut Lbfgs, state: &Value| {
            let err = lbfgs.restore(state).unwrap_err();
            assert!(matches!(err, OptimizerError::State { .. }), "{err:?}");
            err.to_string()
        };
        assert_eq!(
            refused(&mut lbfgs, &Adam::new(0.1).state()),
            "cannot restore the L-BFGS state: it is a state of Adam, not of L-BFGS"
        );
        let mut state = saved.clone();
        state["s"][1] = json!([0.5, 0.5, 0.5]);
        assert_eq!(
            refused(&mut lbfgs, &state),
            "cannot restore the L-BFGS state: \"s[1]\" has 3 entries for 2 parameters"
        );
        state["s"] = json!([[0.5, 0.5]]);
        assert_eq!(
            refused(&mut lbfgs, &state),
            "cannot restore the L-BFGS state: it has 1 steps \"s\" but 3 gradient changes \"y\""
        );
        assert_eq!(
            refused(&mut Lbfgs::new().history(2), &saved),
            "cannot restore the L-BFGS state: its history of 3 pairs does not fit 7 iterations and the history size m = 2"
        );
        assert_eq!(lbfgs.state(), saved);
        // The restored state fixes the number of parameters.
        let mut other = Lbfgs::new().history(3);
        other.restore(&saved).unwrap();
        let err = run_once(&mut other, &mut [1.0], |_| Ok((1.0, vec![1.0]))).unwrap_err();
        assert_eq!(
            err.to_string(),
            "L-BFGS step 8: 1 parameters, but the earlier steps had 2"
        );
        // A fresh state restores a fresh optimiser.
        other.restore(&Lbfgs::new().state()).unwrap();
        assert_eq!(other.iterations(), 0);
    }

    /// One step of `lbfgs` from `x` on `f`.
    fn run_once(
        lbfgs: &mut Lbfgs,
        x: &mut [f64],
        mut f: impl FnMut(&[f64]) -> Result<Evaluation, String>,
    ) -> Result<StepOutcome, StepError<String>> {
        let (value, gradient) = f(x).unwrap();
        lbfgs.step(x, value, &gradient, &mut f)
    }

    type Evaluation = (f64, Vec<f64>);

    #[test]
    fn a_failure_of_the_objective_fails_the_step_and_changes_nothing() {
        let mut lbfgs = Lbfgs::new();
        let mut x = [-1.2, 1.0];
        run(&mut lbfgs, &mut x, rosenbrock, 2);
        let (before, state) = (x, lbfgs.state());
        let (value, gradient) = rosenbrock(&x);
        let mut failing = |_: &[f64]| Err("the simulation diverged".to_string());
        let err = lbfgs
            .step(&mut x, value, &gradient, &mut failing)
            .unwrap_err();
        assert_eq!(err, StepError::Objective("the simulation diverged".into()));
        assert_eq!((x, lbfgs.state()), (before, state.clone()));
        let mut nan = |_: &[f64]| Ok::<_, String>((f64::NAN, vec![0.0, 0.0]));
        let err = lbfgs.step(&mut x, value, &gradient, &mut nan).unwrap_err();
        assert_eq!(
            err.to_string(),
            "L-BFGS step 3: objective value at a line-search point is NaN; the parameters were not changed"
        );
        let mut short = |_: &[f64]| Ok::<_, String>((0.0, vec![0.0]));
        let err = lbfgs
            .step(&mut x, value, &gradient, &mut short)
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "L-BFGS step 3: 1 gradient entries for 2 parameters"
        );
        let mut inf = |_: &[f64]| Ok::<_, String>((0.0, vec![0.0, f64::INFINITY]));
        let err = lbfgs.step(&mut x, value, &gradient, &mut inf).unwrap_err();
        assert_eq!(
            err.to_string(),
            "L-BFGS step 3: gradient entry at a line-search point 1 is inf; the parameters were not changed"
        );
        assert_eq!((x, lbfgs.state()), (before, state));
    }

    #[test]
    fn refused_inputs_and_settings_are_named() {
        let mut lbfgs = Lbfgs::new();
        let f = |p: &[f64]| Ok::<_, String>(quadratic(p));
        let mut x = [0.0; 5];
        let mut refused = |x: &mut [f64], value: f64, gradient: &[f64]| {
            lbfgs
                .step(x, value, gradient, &mut { f })
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            refused(&mut x, f64::INFINITY, &[1.0; 5]),
            "L-BFGS step 1: objective value is inf; the parameters were not changed"
        );
        assert_eq!(
            refused(&mut x, 1.0, &[1.0, 1.0, f64::NAN, 1.0, 1.0]),
            "L-BFGS step 1: gradient entry 2 is NaN; the parameters were not changed"
        );
        assert_eq!(
            refused(&mut x, 1.0, &[1.0; 4]),
            "L-BFGS step 1: 4 gradient entries for 5 parameters"
        );
        assert_eq!(x, [0.0; 5]);
        let settings = |l: Lbfgs| l.check_settings().unwrap_err().to_string();
        assert_eq!(
            settings(Lbfgs::new().history(0)),
            "L-BFGS: the history size m is 0; it must be at least 1"
        );
        assert_eq!(
            settings(Lbfgs::new().max_evaluations(0)),
            "L-BFGS: the line search's evaluation limit is 0; it must be at least 1"
        );
        assert_eq!(
            settings(Lbfgs::new().tolerance_gradient(-1e-6)),
            "L-BFGS: the gradient tolerance is -1e-6; it must be finite and not negative"
        );
        assert_eq!(
            settings(Lbfgs::new().tolerance_cost(f64::NAN)),
            "L-BFGS: the cost tolerance is NaN; it must be finite and not negative"
        );
    }

    #[test]
    fn converges_without_a_step_where_no_decrease_is_possible() {
        // At the minimum: converged before any evaluation.
        let mut lbfgs = Lbfgs::new();
        let mut x = CENTRE;
        let never = |_: &[f64]| -> Result<Evaluation, Infallible> { unreachable!() };
        let progress = lbfgs.step(&mut x, 0.0, &[0.0; 5], &mut { never });
        assert_eq!(progress, Ok(StepOutcome::Converged));
        // A wrong gradient (of −x² for f = x²): no decrease along −g.
        let f = |p: &[f64]| Ok::<_, Infallible>((p[0] * p[0], vec![2.0 * p[0]]));
        let mut x = [1.0];
        let progress = Lbfgs::new().step(&mut x, 1.0, &[-2.0], &mut { f });
        assert_eq!(progress, Ok(StepOutcome::Converged));
        assert_eq!(x, [1.0]);
    }
}
