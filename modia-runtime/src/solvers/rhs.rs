//! The right-hand side as the solvers see it: one call of
//! [`Model::derivatives`], counted and checked for non-finite numbers.

use crate::{Model, ModelError, Scalar, SimError, Slots};

/// Why one evaluation of the right-hand side failed.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The derivative of state `state` (an index) was NaN or infinite, in
    /// its value or in a derivative part.
    NonFinite {
        /// Time of the evaluation.
        t: f64,
        /// Index of the state in [`Model::STATES`].
        state: usize,
    },
    /// The model itself reported an error.
    Model {
        /// Time of the evaluation.
        t: f64,
        /// The model's error.
        source: ModelError,
    },
}

impl Failure {
    /// The user-facing error, naming the state from the model's names.
    pub fn into_error<M: Model>(self) -> SimError {
        match self {
            Failure::NonFinite { t, state } => SimError::NonFinite {
                t,
                variable: M::STATES.get(state).copied().unwrap_or("?"),
            },
            Failure::Model { t, source } => SimError::Model { t, source },
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::NonFinite { t, state } => write!(
                f,
                "the derivative of state {state} (its index) is not finite (NaN or infinite) at t = {}",
                crate::error::num(*t)
            ),
            Failure::Model { t, source } => write!(
                f,
                "model evaluation failed at t = {}: {source}",
                crate::error::num(*t)
            ),
        }
    }
}

impl std::error::Error for Failure {}

/// Whether a number is finite in its value and in every derivative part.
#[inline]
pub fn is_finite<T: Scalar>(x: &T) -> bool {
    x.value().is_finite() && (0..T::PARTIALS).all(|j| x.partial(j).is_finite())
}

/// A model bound to its slots and parameters, counting its evaluations.
pub(crate) struct Rhs<'a, M, S, T> {
    model: &'a M,
    slots: &'a S,
    p: &'a [T],
    /// Number of calls of [`Model::derivatives`] so far.
    pub evaluations: usize,
}

impl<'a, M: Model, S: Slots, T: Scalar> Rhs<'a, M, S, T> {
    /// Binds a model to its slots and flat parameter vector.
    pub fn new(model: &'a M, slots: &'a S, p: &'a [T]) -> Self {
        Rhs {
            model,
            slots,
            p,
            evaluations: 0,
        }
    }

    /// The bound parameter vector.
    pub fn parameters(&self) -> &'a [T] {
        self.p
    }

    /// Computes `dx = f(t, x)`; fails if the model fails or any entry of
    /// `dx` is not finite. Does not allocate.
    #[inline]
    pub fn eval(&mut self, t: f64, x: &[T], dx: &mut [T]) -> Result<(), Failure> {
        self.evaluations += 1;
        self.model
            .derivatives(T::from(t), x, self.p, self.slots, dx)
            .map_err(|source| Failure::Model { t, source })?;
        match dx.iter().position(|d| !is_finite(d)) {
            Some(state) => Err(Failure::NonFinite { t, state }),
            None => Ok(()),
        }
    }
}
