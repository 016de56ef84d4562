//! The jump of the state at an event, with the sensitivities' jump
//! conditions: what forward mode applies in dual numbers and what the
//! adjoint transposes.

use super::iterate::{Clocks, Instant, Outcome, iterate};
use crate::{Model, Scalar, SimError, Slots};
use num_dual::Dual64;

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
    instant: Instant,
    clocks: &Clocks,
    lead: f64,
    out: &mut Vec<T>,
) -> Result<Outcome, SimError> {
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
