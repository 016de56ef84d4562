//! What a gradient gives ([`Gradient`], [`TrajectorySensitivities`]), why
//! it can fail ([`GradientError`]), and the checks every method runs
//! before its solves.
//!
//! (`Direction`, `Loss`, `Wrt` and, for its tests, the forward-mode
//! `gradient` are named here too, for the adjoint, which builds on them.)

use super::Method;
#[cfg(test)]
pub(crate) use super::forward::gradient;
pub(crate) use super::loss::Loss;
use super::loss::LossContext;
pub(crate) use super::wrt::describe;
pub(crate) use super::wrt::{Direction, Wrt};
use crate::error::{check_parameters, check_states, non_finite_cause, num};
use crate::trajectory::Stats;
use crate::{Model, Options, SimError};
use nalgebra::DMatrix;
use std::fmt;

/// Why a gradient or a sensitivity could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum GradientError {
    /// A pass failed (see [`SimError`]), or the request was invalid.
    Sim(SimError),
    /// A sensitivity grew beyond [`GROWTH_BOUND`](super::GROWTH_BOUND)` · (1 + |value|)`.
    SensitivityGrowth {
        /// Save time at which it was found first.
        t: f64,
        /// The state.
        state: &'static str,
        /// The direction, e.g. `parameter m` or `init xdot`.
        direction: String,
        /// The partial `∂state/∂direction`.
        partial: f64,
        /// The value of the state.
        value: f64,
    },
    /// The step size underflowed in a sensitivity solve because a
    /// sensitivity, not the values, dominated the error norm.
    SensitivityStepUnderflow {
        /// Which solve: a forward-mode pass or the adjoint's taped pass.
        pass: String,
        /// The direction whose sensitivity dominated, e.g. `parameter `a``.
        direction: String,
        /// Time at which the step could not be taken.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The loss, or its derivative along a direction, is NaN or infinite
    /// although the trajectory is finite (e.g. `sqrt` of a loss that is 0).
    NonFiniteGradient {
        /// `the loss` or the direction, e.g. `parameter `m``.
        what: String,
        /// The value.
        value: f64,
    },
}

impl fmt::Display for GradientError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GradientError::Sim(e) => e.fmt(f),
            GradientError::SensitivityGrowth {
                t,
                state,
                direction,
                partial,
                value,
            } => write!(
                f,
                "the sensitivity of state `{state}` to {direction} grew to {partial:e} at t = {} \
                 (state value {value:e}); the sensitivity equations are probably integrated \
                 unstably (tighten the tolerances or use a stiff solver)",
                num(*t)
            ),
            GradientError::SensitivityStepUnderflow {
                pass,
                direction,
                t,
                h,
            } => write!(
                f,
                "step size underflow at t = {} (h = {h:e}) in {pass}: the error norm was dominated \
                 by the sensitivity to {direction}, not by the values. Try ErrorNorm::ValuesOnly \
                 (steps chosen for the values; check the gradient against a tighter tolerance), \
                 the adjoint (Method::Adjoint, one pass steered along a \
                 random combination of the directions), or a looser atol (the partials are \
                 measured with the states' atol)",
                num(*t)
            ),
            GradientError::NonFiniteGradient { what, value } => write!(
                f,
                "the derivative of the loss with respect to {what} is {} (the trajectory is finite; \
                 check the loss where it is evaluated)",
                non_finite_cause(*value)
            ),
        }
    }
}

impl std::error::Error for GradientError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            GradientError::Sim(e) => Some(e),
            GradientError::SensitivityGrowth { .. }
            | GradientError::SensitivityStepUnderflow { .. }
            | GradientError::NonFiniteGradient { .. } => None,
        }
    }
}

impl From<SimError> for GradientError {
    fn from(e: SimError) -> Self {
        GradientError::Sim(e)
    }
}

/// The value and the gradient of a loss.
#[derive(Debug, Clone, PartialEq)]
pub struct Gradient {
    /// The loss of the `f64` solve at the requested options (what
    /// simulating at them gives), whatever the method: that solve runs
    /// beside the method's own dual-number solves.
    pub value: f64,
    /// `∂loss/∂direction` for each of [`Gradient::directions`].
    pub gradient: Vec<f64>,
    /// The resolved directions, in the order of the gradient.
    pub directions: Vec<Direction>,
    /// The method that computed it ([`Method::Auto`] resolved: what it chose).
    pub method: Method,
    /// Number of dual-number passes run (forward mode), 1 for the adjoint.
    pub passes: usize,
    /// Largest `|loss of a dual-number solve − value|`: of the passes in
    /// forward mode, of the adjoint's forward solve.
    pub value_spread: f64,
    /// Work of all solves together.
    pub stats: Stats,
    /// Work of each pass.
    pub pass_stats: Vec<Stats>,
}

/// Saved states and their sensitivities `∂x(t_k)/∂(wrt)`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectorySensitivities {
    /// The save times `t_k`.
    pub times: Vec<f64>,
    /// The states at each save time (from the `f64` solve).
    pub states: Vec<Vec<f64>>,
    /// At each save time, the `n_states × n_directions` matrix of
    /// `∂x_i(t_k)/∂direction_j`.
    pub sensitivities: Vec<DMatrix<f64>>,
    /// The resolved directions (the columns).
    pub directions: Vec<Direction>,
    /// Number of forward-mode passes run.
    pub passes: usize,
    /// Largest difference of a saved state of a pass from the `f64` solve.
    pub value_spread: f64,
    /// Work of all solves together.
    pub stats: Stats,
}

/// A [`SimError::StepSizeUnderflow`] that a sensitivity dominated as
/// [`GradientError::SensitivityStepUnderflow`] in `pass`, with
/// `direction(j)` naming derivative part `j`; any other error as it is.
pub(crate) fn underflow_in(
    e: SimError,
    pass: &str,
    direction: impl Fn(usize) -> String,
) -> GradientError {
    match e {
        SimError::StepSizeUnderflow {
            t,
            h,
            partial: Some(j),
        } => GradientError::SensitivityStepUnderflow {
            pass: pass.to_string(),
            direction: direction(j),
            t,
            h,
        },
        e => e.into(),
    }
}

/// `g`, unless its value or an entry of its gradient is not finite.
pub(crate) fn finished<M: Model>(g: Gradient) -> Result<Gradient, GradientError> {
    if !g.value.is_finite() {
        return Err(GradientError::NonFiniteGradient {
            what: "itself (the loss value)".into(),
            value: g.value,
        });
    }
    match g.gradient.iter().position(|v| !v.is_finite()) {
        Some(j) => Err(GradientError::NonFiniteGradient {
            what: describe::<M>(g.directions[j]),
            value: g.gradient[j],
        }),
        None => Ok(g),
    }
}

/// Checks that `init` has one entry per state.
pub(crate) fn check_init<M: Model>(init: &[Option<f64>]) -> Result<(), SimError> {
    Ok(check_states::<M>(
        "the initial values (None for the model's init)",
        init.len(),
    )?)
}

/// Validates the request and resolves the directions.
pub(crate) fn prepare<M: Model>(p: &[f64], wrt: &Wrt) -> Result<Vec<Direction>, SimError> {
    check_parameters::<M>(p.len())?;
    wrt.resolve::<M>(p.len())
}

/// The options of the solves of a loss over `[t0, t1]`, once the loss is
/// checked against the model and the span ([`Loss::bind`]).
pub(crate) fn loss_options<M: Model, L: Loss>(
    opts: &Options,
    loss: &L,
    t0: f64,
    t1: f64,
) -> Result<Options, SimError> {
    loss.bind(&LossContext::of::<M>(t0, t1))?;
    let mut o = opts.clone().dense(false);
    if let Some(ts) = loss.checkpoints() {
        o = o.saveat(ts);
    }
    Ok(o)
}
