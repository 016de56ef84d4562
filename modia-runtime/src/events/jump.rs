//! The jump of the state at an event, with the sensitivities' jump
//! conditions: what forward mode applies in dual numbers and what the
//! adjoint transposes.

use super::continuous_never_here;
use super::iterate::{Clocks, Instant, Outcome, iterate};
use crate::autodiff::forward_vjp;
use crate::{Model, Scalar, SimError, Slots};
use num_dual::Dual64;

/// What re-running the jump of an event needs besides its time, state and
/// trigger: the kind of instant, the clocks and how far ahead relations
/// are judged (see [`iterate`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Replay {
    /// The kind of instant.
    pub instant: Instant,
    /// The clocks of the solve.
    pub clocks: Clocks,
    /// The lead of the relations, in model time.
    pub lead: f64,
}

/// Maps the state `x` just before an event at `tau` to the state just
/// after it (in place), by the event iteration.
///
/// When the event is the crossing of relation `trigger`, its time depends
/// on the parameters and initial values through `d(τ, x(τ)) = 0` (`d` the
/// relation's difference): `dτ = −(∂d/∂x·s + ∂d/∂p) / ḋ` with `ḋ` the
/// difference's rate along the right-hand side `f⁻` before the event. In
/// dual numbers the state is first carried to the perturbed event time
/// (`x + f⁻·dτ`), the iteration runs at time `τ + dτ`, and the result is
/// carried back along the right-hand side `f⁺` after it (`− f⁺·dτ`): the
/// classical jump conditions of the sensitivities, so that the dual parts
/// after the call are the sensitivities of the state just after the event
/// at the fixed time `τ`. In `f64` (and for time events, whose time is
/// fixed) this is the plain iteration.
#[allow(clippy::too_many_arguments)]
pub(crate) fn jump<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    tau: f64,
    x: &mut [T],
    trigger: Option<usize>,
    replay: &Replay,
    out: &mut Vec<T>,
) -> Result<Outcome, SimError> {
    continuous_never_here!(M);
    let Replay {
        instant,
        ref clocks,
        lead,
    } = *replay;
    let Some(k) = trigger.filter(|_| T::PARTIALS > 0) else {
        return iterate(model, slots, p, T::from(tau), x, instant, clocks, lead, out);
    };
    let relation = &M::EVENTS.relations[k];
    let model_error = |source| SimError::Model { t: tau, source };
    let n = x.len();
    let mut f_minus = vec![T::zero(); n];
    model
        .derivatives(T::from(tau), x, p, slots, &mut f_minus)
        .map_err(model_error)?;
    // ḋ: the difference's rate along f⁻ (a time-direction dual number).
    let x_dot: Vec<Dual64> = x
        .iter()
        .zip(&f_minus)
        .map(|(x, f)| Dual64::new(x.value(), f.value()))
        .collect();
    let p_real: Vec<Dual64> = p.iter().map(|v| Dual64::from(v.value())).collect();
    let mut rates = vec![Dual64::from(0.0); M::VARIABLES.len()];
    model
        .observe(Dual64::new(tau, 1.0), &x_dot, &p_real, slots, &mut rates)
        .map_err(model_error)?;
    let rate = rates[relation.difference].eps;
    out.resize(M::VARIABLES.len(), T::zero());
    model
        .observe(T::from(tau), x, p, slots, out)
        .map_err(model_error)?;
    let d = out[relation.difference];
    if rate == 0.0 || !rate.is_finite() {
        return Err(SimError::GrazingEvent {
            t: tau,
            relation: relation.text,
        });
    }
    // The pure dual part of the event time.
    let dtau = -(d - T::from(d.value())) / T::from(rate);
    for (x, f) in x.iter_mut().zip(&f_minus) {
        *x += *f * dtau;
    }
    let outcome = iterate(
        model,
        slots,
        p,
        T::from(tau) + dtau,
        x,
        instant,
        clocks,
        lead,
        out,
    )?;
    let mut f_plus = vec![T::zero(); n];
    model
        .derivatives(T::from(tau), x, p, slots, &mut f_plus)
        .map_err(model_error)?;
    for (x, f) in x.iter_mut().zip(&f_plus) {
        *x -= *f * dtau;
    }
    Ok(outcome)
}

/// The adjoint of an event: `x̄⁻ = (∂x⁺/∂x⁻)ᵀ·x̄⁺` into `y_bar` (which
/// holds `x̄⁺` on entry) and `p̄ += (∂x⁺/∂p)ᵀ·x̄⁺`, for the event of the
/// solve at `tau` from the state `left`, by forward mode over [`jump`]
/// (so with the same jump conditions). Events are few, so chunks of dual
/// numbers over states and parameters are cheap enough.
#[allow(clippy::too_many_arguments)]
pub(crate) fn jump_vjp<M: Model, S: Slots>(
    model: &M,
    slots: &S,
    p: &[f64],
    tau: f64,
    left: &[f64],
    trigger: Option<usize>,
    replay: &Replay,
    y_bar: &mut [f64],
    p_bar: &mut [f64],
) -> Result<(), SimError> {
    continuous_never_here!(M);
    let mut x_bar = vec![0.0; left.len()];
    forward_vjp((left, p), y_bar, (&mut x_bar, p_bar), |x, p, right| {
        right.copy_from_slice(x);
        let mut out = Vec::new();
        jump(model, slots, p, tau, right, trigger, replay, &mut out).map(|_| ())
    })?;
    y_bar.copy_from_slice(&x_bar);
    Ok(())
}
