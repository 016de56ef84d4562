//! The contract between generated models and the runtime.
//!
//! Every type produced by `model!` implements [`Model`]. The solvers, the
//! result type and the sensitivities only ever talk to a model through this
//! trait, so a hand-written model (for a benchmark or a test) works the same.

use crate::Scalar;
use crate::events::Events;
use crate::slots::Slots;
use crate::structure::Structure;
use std::fmt;

/// An error raised while evaluating a model's equations at one point.
///
/// The solver adds the time at which it happened; see [`crate::SimError`].
#[derive(Debug, Clone, PartialEq)]
pub enum ModelError {
    /// An algebraic loop could not be solved.
    LoopNotConverged {
        /// Which block (its index in [`Structure::blocks`]).
        block: usize,
        /// The iteration variables of the block.
        tearing_variables: Vec<&'static str>,
        /// Norm of the residuals when the iteration stopped.
        residual_norm: f64,
    },
    /// The iteration matrix (the Jacobian of the residuals in the tearing
    /// variables) of an algebraic loop is singular: near these values its
    /// equations do not determine the variables.
    SingularLoop {
        /// Which block (its index in [`Structure::blocks`]).
        block: usize,
        /// The iteration variables of the block.
        tearing_variables: Vec<&'static str>,
        /// The variable whose column of the matrix depends on the others.
        dependent: &'static str,
        /// The values of the tearing variables where it happened (empty
        /// for a linear loop, whose matrix is the same everywhere).
        at: Vec<f64>,
    },
    /// A state, parameter or output slice of the wrong length was passed.
    Dimension {
        /// Which argument (`"states"`, `"parameters"`, ...).
        argument: &'static str,
        /// The length the model needs.
        expected: usize,
        /// The length given.
        given: usize,
    },
    /// An `init` value given to a variable that did not become a state
    /// differs from the value the equations give it at the initial state.
    InconsistentInit {
        /// The variable with the `init`.
        variable: &'static str,
        /// The `init` value requested.
        requested: f64,
        /// The value computed from the initial state and the parameters.
        computed: f64,
    },
    /// Newton on the initial equations did not converge (or reached a
    /// non-finite residual) from the guesses of the states they determine.
    InitialNotConverged {
        /// The initial equations ([`Structure::initial_equations`]).
        equations: Vec<&'static str>,
        /// The states they determine.
        states: Vec<&'static str>,
        /// Norm of their residuals when the iteration stopped.
        residual_norm: f64,
    },
    /// The Jacobian of the initial equations in the states they determine
    /// is singular: near these values the equations do not determine them.
    InitialSingular {
        /// The initial equations ([`Structure::initial_equations`]).
        equations: Vec<&'static str>,
        /// The states they determine.
        states: Vec<&'static str>,
        /// The state whose column of the matrix depends on the others.
        dependent: &'static str,
        /// The values of the states where it happened.
        at: Vec<f64>,
    },
    /// A user's function or a slot refused its arguments.
    Evaluation {
        /// What failed, for the modeler.
        message: String,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::LoopNotConverged {
                block,
                tearing_variables,
                residual_norm,
            } => write!(
                f,
                "the algebraic loop of block {block} (tearing variables {}) did not converge: residual norm {residual_norm:e}",
                tearing_variables.join(", ")
            ),
            ModelError::SingularLoop {
                block,
                tearing_variables,
                dependent,
                at,
            } => {
                let values: Vec<String> = tearing_variables
                    .iter()
                    .zip(at)
                    .map(|(v, x)| format!("{v} = {}", crate::error::num(*x)))
                    .collect();
                let names = tearing_variables.join(", ");
                if values.is_empty() {
                    write!(
                        f,
                        "the linear algebraic loop of block {block} (tearing variables {names}) has a singular matrix: its equations do not determine `{dependent}` at these parameter and input values (they restate or contradict each other there); check the parameters the loop's coefficients depend on"
                    )
                } else {
                    write!(
                        f,
                        "the algebraic loop of block {block} (tearing variables {names}) has a singular iteration matrix at {}: its equations do not determine `{dependent}` there; give `{dependent}` a `start` value away from this point, or, if the model degenerates here (a constraint whose chosen states cannot describe this position), rewrite the equations so that other variables are solved for",
                        values.join(", ")
                    )
                }
            }
            ModelError::Dimension {
                argument,
                expected,
                given,
            } => {
                write!(
                    f,
                    "the model needs {expected} {argument}, but {given} were given"
                )
            }
            ModelError::InconsistentInit {
                variable,
                requested,
                computed,
            } => write!(
                f,
                "inconsistent initial value: `{variable}` is not a state; its init requests {requested}, but the initial states give {computed}"
            ),
            ModelError::InitialNotConverged {
                equations,
                states,
                residual_norm,
            } => write!(
                f,
                "the initial equations ({}) did not converge for the states {}: Newton from their start values stopped at residual norm {residual_norm:e}; give these states `start` values nearer the solution",
                equations.join("; "),
                states.join(", ")
            ),
            ModelError::InitialSingular {
                equations,
                states,
                dependent,
                at,
            } => {
                let values: Vec<String> = (states.iter().zip(at))
                    .map(|(v, x)| format!("{v} = {}", crate::error::num(*x)))
                    .collect();
                write!(
                    f,
                    "the initial equations ({}) have a singular Jacobian in the states {} at {}: they do not determine `{dependent}` there; give `{dependent}` a `start` value away from this point, or an `init`",
                    equations.join("; "),
                    states.join(", "),
                    values.join(", ")
                )
            }
            ModelError::Evaluation { message } => f.write_str(message),
        }
    }
}

impl std::error::Error for ModelError {}

/// A compiled acausal model: sizes, names and the generated equations.
///
/// The flat parameter vector `p` holds the physical parameters in the order of
/// [`Model::PARAMETERS`] (slot weights follow them once a model has slots).
/// The state vector `x` is ordered as [`Model::STATES`]. Every method is
/// generic over the [`Scalar`], so the same code yields values (`f64`) and
/// derivatives (dual numbers).
pub trait Model {
    /// Name of the model as written in `model!`.
    const NAME: &'static str;
    /// Names of the states, in the order of the state vector.
    const STATES: &'static [&'static str];
    /// Names of the entries of the flat parameter vector.
    const PARAMETERS: &'static [&'static str];
    /// Names of every signal that [`Model::observe`] writes, in its order:
    /// the states, then the algebraic variables, then the state derivatives
    /// as `der(x)`.
    const VARIABLES: &'static [&'static str];
    /// The generated Rust source of this model, pretty-printed.
    const SOURCE: &'static str;
    /// The model's relations, `when` clauses and clocks, by index into
    /// [`Model::STATES`] and [`Model::VARIABLES`] (see [`crate::events`]);
    /// none by default.
    const EVENTS: Events = Events::NONE;

    /// Computes the flat parameter vector from the values a user set.
    ///
    /// `given[i]` overrides parameter `i`; a parameter left at `None` takes its
    /// default expression, evaluated after the parameters it depends on, so a
    /// default such as `b = 2 * a` follows a changed `a`.
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]);

    /// How the resolved parameter vector moves with parameter `i`: `(j,
    /// ∂p_j/∂p_i)` for every other entry `j` whose default depends on `i`,
    /// directly or through others, and that `given` leaves at its default
    /// (a component's `m` bound to the model's `m`). A derivative with
    /// respect to `i` is one with respect to setting `i`, so it follows
    /// these entries too. None by default: a model whose defaults are
    /// constants (the macro generates this for the others).
    fn parameter_partials(&self, given: &[Option<f64>], i: usize) -> Vec<(usize, f64)> {
        let _ = (given, i);
        Vec::new()
    }

    /// Writes the initial state (the `init` values, which may depend on the
    /// parameters) into `x0`.
    fn initial_state<T: Scalar>(&self, p: &[T], x0: &mut [T]);

    /// Checks the `init` values of the variables that did not become states
    /// (Modia's rule: honoured if consistent, an error otherwise).
    ///
    /// `x0` is the initial state at time `t0` (from
    /// [`Model::initial_state`], possibly overridden by the user). Every
    /// variable with an `init` that is not a state is computed from it and
    /// compared with its `init` expression at the parameters `p`; the first
    /// one that differs by more than [`INIT_TOLERANCE`] (relative) is
    /// returned as [`ModelError::InconsistentInit`]. Simulations and
    /// gradients call this before integrating. The default accepts every
    /// initial state (a model without such `init` values).
    fn check_initial<S: Slots>(
        &self,
        t0: f64,
        x0: &[f64],
        p: &[f64],
        slots: &S,
    ) -> Result<(), ModelError> {
        let _ = (t0, x0, p, slots);
        Ok(())
    }

    /// The residuals `lhs − rhs` of the initial equations at time `t` and
    /// state `x`, in the order of [`Structure::initial_equations`], into
    /// `residuals`; every quantity in them is computed from `x` by the
    /// model's equations. [`crate::initial::solve_initial`] solves them
    /// for the states they determine. A model without initial equations
    /// (the default) has none to write.
    fn initial_residuals<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        slots: &S,
        residuals: &mut [T],
    ) -> Result<(), ModelError> {
        let _ = (t, x, p, slots, residuals);
        Ok(())
    }

    /// Computes the state derivatives `dx` at time `t`.
    ///
    /// Straight-line generated code without heap allocation. `slots` supplies
    /// the neural networks of `#[replace_with_ann]` equations; `&()` runs
    /// every slot with its original physics.
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        slots: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError>;

    /// Adds the vector–Jacobian products of [`Model::derivatives`] at
    /// `(t, x, p)`: `x_bar += (∂f/∂x)ᵀ·v_bar` and `p_bar += (∂f/∂p)ᵀ·v_bar`,
    /// where `f` is what `derivatives` writes into `dx` and `p_bar` covers
    /// the whole parameter vector (physical parameters, then slot weights).
    ///
    /// This is the reverse-mode building block of the adjoint: one call
    /// costs a few right-hand sides whatever the number of parameters.
    /// `model!` generates it symbolically; the default (for hand-written
    /// models) runs `derivatives` in forward mode, eight states or
    /// parameters per evaluation.
    #[allow(clippy::too_many_arguments)]
    fn derivatives_vjp<S: Slots>(
        &self,
        t: f64,
        x: &[f64],
        p: &[f64],
        slots: &S,
        v_bar: &[f64],
        x_bar: &mut [f64],
        p_bar: &mut [f64],
    ) -> Result<(), ModelError> {
        crate::autodiff::forward_vjp((x, p), v_bar, (x_bar, p_bar), |x, p, dx| {
            self.derivatives(t.into(), x, p, slots, dx)
        })
    }

    /// Computes every signal of [`Model::VARIABLES`] at time `t` into `out`.
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        slots: &S,
        out: &mut [T],
    ) -> Result<(), ModelError>;

    /// Times at which the equations have a kink or a jump that the solver
    /// must step onto exactly (from `if` conditions on `time`).
    fn time_events(&self, _p: &[f64]) -> Vec<f64> {
        Vec::new()
    }

    /// The result of causalization: matching, sorted blocks, states.
    fn structure(&self) -> &'static Structure;
}

/// Relative tolerance of the `init` check of [`Model::check_initial`]:
/// `|requested − computed| ≤ INIT_TOLERANCE · max(1, |requested|, |computed|)`.
pub const INIT_TOLERANCE: f64 = 1e-8;

/// The check of one `init` value of a variable that is not a state
/// (generated `check_initial` calls it for each).
pub fn check_init(variable: &'static str, requested: f64, computed: f64) -> Result<(), ModelError> {
    let scale = 1f64.max(requested.abs()).max(computed.abs());
    if (requested - computed).abs() <= INIT_TOLERANCE * scale {
        Ok(())
    } else {
        Err(ModelError::InconsistentInit {
            variable,
            requested,
            computed,
        })
    }
}

/// `slice` as an array of the length a model needs, or the error that names
/// the argument. Generated code converts its arguments with this once, so
/// the equations below index without bounds checks.
#[inline(always)]
pub fn fixed<'a, T, const N: usize>(
    slice: &'a [T],
    argument: &'static str,
) -> Result<&'a [T; N], ModelError> {
    let given = slice.len();
    slice.try_into().map_err(|_| ModelError::Dimension {
        argument,
        expected: N,
        given,
    })
}

/// The mutable counterpart of [`fixed`].
#[inline(always)]
pub fn fixed_mut<'a, T, const N: usize>(
    slice: &'a mut [T],
    argument: &'static str,
) -> Result<&'a mut [T; N], ModelError> {
    let given = slice.len();
    slice.try_into().map_err(|_| ModelError::Dimension {
        argument,
        expected: N,
        given,
    })
}

/// The physical parameters as an array of the length a model needs, and the
/// slot weights after them, whose length must be what `slots` expects.
#[inline(always)]
pub fn split_parameters<'a, T, S: crate::Slots, const N: usize>(
    params: &'a [T],
    slots: &S,
) -> Result<(&'a [T; N], &'a [T]), ModelError> {
    let expected = N + slots.weight_count();
    if params.len() != expected {
        return Err(ModelError::Dimension {
            argument: "parameters (physical and slot weights)",
            expected,
            given: params.len(),
        });
    }
    let (physical, weights) = params.split_at(N);
    Ok((physical.try_into().expect("length checked"), weights))
}

/// The mutable counterpart of [`split_parameters`], for the parameter
/// adjoints of a generated [`Model::derivatives_vjp`].
#[doc(hidden)]
#[inline(always)]
pub fn split_parameters_mut<'a, T, S: crate::Slots, const N: usize>(
    params: &'a mut [T],
    slots: &S,
) -> Result<(&'a mut [T; N], &'a mut [T]), ModelError> {
    let expected = N + slots.weight_count();
    if params.len() != expected {
        return Err(ModelError::Dimension {
            argument: "parameter adjoints (physical and slot weights)",
            expected,
            given: params.len(),
        });
    }
    let (physical, weights) = params.split_at_mut(N);
    Ok((physical.try_into().expect("length checked"), weights))
}

/// `N` zeros on the heap: the computed values that the loops of a large
/// re-rolled model read and write (too many for the stack in dual numbers).
/// A fixed-size array, so that the loops index it without bounds checks.
#[doc(hidden)]
pub fn zeros<T: crate::Scalar, const N: usize>() -> Box<[T; N]> {
    vec![T::from(0.0); N]
        .into_boxed_slice()
        .try_into()
        .unwrap_or_else(|_| unreachable!("the vector has N entries"))
}
