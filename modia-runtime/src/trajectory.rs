//! The result of a generic solve: states at the save points, the final
//! state, the dense output and the solver statistics, in any [`Scalar`].
//!
//! This is what sensitivities and losses work on (run in dual numbers, the
//! saved states carry the derivatives of the trajectory). The by-name view
//! for users is [`crate::Solution`].

use crate::dense::DenseOutput;
use crate::{Scalar, SimError};

/// Work done by a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Steps kept.
    pub accepted_steps: usize,
    /// Steps tried and thrown away (error too large, or a non-finite stage).
    pub rejected_steps: usize,
    /// Calls of the model's `derivatives` (stages, the initial-step guess,
    /// and one re-evaluation after each stop). Rosenbrock methods also
    /// evaluate `f` at the start of every step; the dual-number evaluations
    /// of their Jacobians are not counted here.
    pub derivative_evaluations: usize,
    /// Jacobians `∂f/∂x` (with `∂f/∂t`) evaluated: one per step start of a
    /// Rosenbrock method (reused when a step is retried), 0 for explicit methods.
    pub jacobian_evaluations: usize,
    /// LU factorisations of the iteration matrix `I/(hγ) − J`: one per
    /// attempted step of a Rosenbrock method, 0 for explicit methods.
    pub lu_factorizations: usize,
    /// Nonlinear algebraic loops solved by Newton's method, in every
    /// evaluation of the model (see [`crate::nonlinear::newton_stats`]).
    pub newton_solves: u64,
    /// Newton iterations over all of those solves.
    pub newton_iterations: u64,
}

impl Stats {
    /// Adds the Newton work this thread did since `start` was read.
    pub(crate) fn add_newton_since(&mut self, start: crate::nonlinear::NewtonStats) {
        let now = crate::nonlinear::newton_stats();
        self.newton_solves += now.solves.saturating_sub(start.solves);
        self.newton_iterations += now.iterations.saturating_sub(start.iterations);
    }
}

/// Field-wise sum (the work of several solves, e.g. chunked gradient passes).
impl std::ops::Add for Stats {
    type Output = Stats;
    fn add(self, o: Stats) -> Stats {
        Stats {
            accepted_steps: self.accepted_steps + o.accepted_steps,
            rejected_steps: self.rejected_steps + o.rejected_steps,
            derivative_evaluations: self.derivative_evaluations + o.derivative_evaluations,
            jacobian_evaluations: self.jacobian_evaluations + o.jacobian_evaluations,
            lu_factorizations: self.lu_factorizations + o.lu_factorizations,
            newton_solves: self.newton_solves + o.newton_solves,
            newton_iterations: self.newton_iterations + o.newton_iterations,
        }
    }
}

/// One event of a solve: when, why, and the state on both sides of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Event<T> {
    /// Its time.
    pub t: f64,
    /// The relation whose crossing was located there (an index into
    /// [`crate::Events::relations`]); `None` for the initial and terminal
    /// events and for events at stops (clock ticks, time events).
    pub trigger: Option<usize>,
    /// The conditions of the `when` clauses that fired, as written.
    pub fired: Vec<&'static str>,
    /// The relations that switched, as written.
    pub switched: Vec<&'static str>,
    /// The state just before the event (the left limit).
    pub left: Vec<T>,
    /// The state just after it, from which the solve went on.
    pub right: Vec<T>,
}

/// States of a solve at its save points, in the scalar type of the solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory<T> {
    n: usize,
    t: Vec<f64>,
    x: Vec<T>,
    t_final: f64,
    x_final: Vec<T>,
    stats: Stats,
    dense: Option<DenseOutput<T>>,
    events: Vec<Event<T>>,
    observed: Observed<T>,
}

/// Algebraic variables at the save points, for losses that read them
/// ([`crate::Loss::observed`]): the sensitivity layer computes them with the
/// model's `observe` after the solve, in the solve's scalar type, so their
/// derivatives carry through.
#[derive(Debug, Clone, PartialEq)]
struct Observed<T> {
    /// Indices into [`crate::Model::VARIABLES`].
    variables: Vec<usize>,
    /// `len()·variables.len()` values, save point after save point.
    values: Vec<T>,
}

impl<T: Scalar> Trajectory<T> {
    /// Assembles a trajectory (used by the solvers).
    pub(crate) fn new(
        n: usize,
        t: Vec<f64>,
        x: Vec<T>,
        t_final: f64,
        x_final: Vec<T>,
        stats: Stats,
        dense: Option<DenseOutput<T>>,
    ) -> Self {
        debug_assert_eq!(x.len(), t.len() * n);
        Trajectory {
            n,
            t,
            x,
            t_final,
            x_final,
            stats,
            dense,
            events: Vec::new(),
            observed: Observed {
                variables: Vec::new(),
                values: Vec::new(),
            },
        }
    }

    /// Attaches the values of the model's variables `variables` (indices
    /// into [`crate::Model::VARIABLES`]) at every save point,
    /// `len()·variables.len()` of them, save point after save point.
    pub(crate) fn attach_observed(&mut self, variables: Vec<usize>, values: Vec<T>) {
        debug_assert_eq!(values.len(), self.t.len() * variables.len());
        self.observed = Observed { variables, values };
    }

    /// The variables attached by the sensitivity layer for a loss that
    /// reads algebraic variables (indices into [`crate::Model::VARIABLES`]);
    /// empty otherwise.
    pub fn observed_variables(&self) -> &[usize] {
        &self.observed.variables
    }

    /// The attached variables at save point `k`, in the order of
    /// [`Trajectory::observed_variables`].
    pub fn observed(&self, k: usize) -> &[T] {
        let m = self.observed.variables.len();
        &self.observed.values[k * m..(k + 1) * m]
    }

    /// The attached variables at every save point, to be changed in place.
    pub(crate) fn observed_mut(&mut self) -> &mut [T] {
        &mut self.observed.values
    }

    /// The trajectory with the events of its solve.
    pub(crate) fn with_events(mut self, events: Vec<Event<T>>) -> Self {
        self.events = events;
        self
    }

    /// The events of the solve, in time order (none for a model without
    /// events). When every step is saved, an event's time appears twice
    /// among the save points: with the left and then with the right value.
    pub fn events(&self) -> &[Event<T>] {
        &self.events
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n
    }

    /// The save times, increasing.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Number of save points.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no save points (an empty `saveat` list: only the
    /// final state is kept).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The state at save point `k` (`k < len()`), ordered as the model's states.
    pub fn saved(&self, k: usize) -> &[T] {
        &self.x[k * self.n..(k + 1) * self.n]
    }

    /// All saved states, save point after save point (`len()·n_states()` entries).
    pub fn states(&self) -> &[T] {
        &self.x
    }

    /// State `i` at every save point.
    pub fn component(&self, i: usize) -> impl ExactSizeIterator<Item = T> + '_ {
        self.x.chunks_exact(self.n.max(1)).map(move |row| row[i])
    }

    /// The time the solve reached (the end of the span).
    pub fn final_time(&self) -> f64 {
        self.t_final
    }

    /// The state at [`Trajectory::final_time`].
    pub fn final_state(&self) -> &[T] {
        &self.x_final
    }

    /// Steps and evaluations spent.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The saved states and the final state, to be changed in place.
    pub(crate) fn states_mut(&mut self) -> (&mut [T], &mut [T]) {
        (&mut self.x, &mut self.x_final)
    }

    /// The real parts of a trajectory solved in dual numbers: the
    /// trajectory an `f64` solve on the same steps gives.
    pub fn values(&self) -> Trajectory<f64> {
        let real = |v: &[T]| v.iter().map(Scalar::value).collect();
        Trajectory {
            n: self.n,
            t: self.t.clone(),
            x: real(&self.x),
            t_final: self.t_final,
            x_final: real(&self.x_final),
            stats: self.stats,
            dense: self.dense.as_ref().map(DenseOutput::values),
            events: (self.events.iter())
                .map(|e| Event {
                    t: e.t,
                    trigger: e.trigger,
                    fired: e.fired.clone(),
                    switched: e.switched.clone(),
                    left: real(&e.left),
                    right: real(&e.right),
                })
                .collect(),
            observed: Observed {
                variables: self.observed.variables.clone(),
                values: real(&self.observed.values),
            },
        }
    }

    /// The stored dense output, if the solve kept it ([`crate::Options::dense`]).
    pub fn dense(&self) -> Option<&DenseOutput<T>> {
        self.dense.as_ref()
    }

    /// The state at any time `t` of the span, from the dense output.
    ///
    /// Fails with [`SimError::OutOfSpan`] outside the span and with
    /// [`crate::OptionsError::NoDenseOutput`] if the solve was run with `dense(false)`.
    pub fn interpolate(&self, t: f64, out: &mut [T]) -> Result<(), SimError> {
        match &self.dense {
            Some(d) => d.eval(t, out),
            None => Err(crate::OptionsError::NoDenseOutput.into()),
        }
    }
}
