//! Algebraic variables in losses: computed at the save points by the
//! model's `observe` in the solve's number type (so forward mode carries
//! their derivatives), and for the adjoint pulled back through `observe`
//! to the saved states and the parameters.

use crate::autodiff::forward_vjp;
use crate::trajectory::Trajectory;
use crate::{Model, Scalar, SimError, Slots};

/// Attaches the model's variables `variables` (indices into
/// [`Model::VARIABLES`]) at every save point of `traj`, observed at the
/// parameters `p`; nothing when `variables` is empty.
pub(crate) fn attach<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    traj: &mut Trajectory<T>,
    variables: &[usize],
) -> Result<(), SimError> {
    if variables.is_empty() {
        return Ok(());
    }
    let mut all = vec![T::zero(); M::VARIABLES.len()];
    let mut values = Vec::with_capacity(traj.len() * variables.len());
    for k in 0..traj.len() {
        let t = traj.times()[k];
        model
            .observe(T::constant(t), traj.saved(k), p, slots, &mut all)
            .map_err(|source| SimError::Model { t, source })?;
        values.extend(variables.iter().map(|&v| all[v]));
    }
    traj.attach_observed(variables.to_vec(), values);
    Ok(())
}

/// The `f64` values of `traj` (solved in any number type) with the
/// variables `variables` observed at the real parts `p` of its parameters.
pub(crate) fn real_values<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[f64],
    traj: &Trajectory<T>,
    variables: &[usize],
) -> Result<Trajectory<f64>, SimError> {
    let mut values = traj.values();
    attach(model, slots, p, &mut values, variables)?;
    Ok(values)
}

/// `saved_bar += (∂y/∂x)ᵀ ȳ` and `p_bar += (∂y/∂p)ᵀ ȳ` at every save point
/// of `traj`, for the attached variables `y` with adjoints `y_bar`
/// (`len·m` entries, save point after save point). Save points whose
/// adjoints are all zero are skipped.
pub(crate) fn pull_back<M: Model, S: Slots>(
    model: &M,
    slots: &S,
    p: &[f64],
    traj: &Trajectory<f64>,
    y_bar: &[f64],
    saved_bar: &mut [f64],
    p_bar: &mut [f64],
) -> Result<(), SimError> {
    let variables = traj.observed_variables();
    let (n, m) = (traj.n_states(), variables.len());
    if m == 0 {
        return Ok(());
    }
    let mut all_bar = vec![0.0; M::VARIABLES.len()];
    for k in 0..traj.len() {
        let bar = &y_bar[k * m..(k + 1) * m];
        if bar.iter().all(|&b| b == 0.0) {
            continue;
        }
        all_bar.iter_mut().for_each(|b| *b = 0.0);
        for (&v, &b) in variables.iter().zip(bar) {
            all_bar[v] += b;
        }
        let t = traj.times()[k];
        forward_vjp(
            (traj.saved(k), p),
            &all_bar,
            (&mut saved_bar[k * n..(k + 1) * n], &mut *p_bar),
            |x, p, out| model.observe(t.into(), x, p, slots, out),
        )
        .map_err(|source| SimError::Model { t, source })?;
    }
    Ok(())
}
