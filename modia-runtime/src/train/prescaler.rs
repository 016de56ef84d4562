//! Fitting a slot's input map ([`crate::ann::Prescaled`]) to the range its
//! inputs take along the training trajectories, simulated with the
//! physics in the slot, so that the network sees inputs of order one.

use super::TrainError;
use super::dataset::Dataset;
use crate::ann::Scaling;
use crate::{Model, Options, Simulation};

/// The input map of slot `slot` that sends the range each of its inputs
/// takes along the experiments of `data` (simulated by `physics`, the model
/// with every slot by its equations, at every solver step of `options`,
/// each experiment with its overrides and initial values) onto `[-1, 1]`:
/// `offset` the middle of the range, `scale` two over its width (1 for an
/// input that does not vary, which is then only centred). Set it with
/// [`Simulation::set_prescaler`] on a [`crate::ann::Prescaled`] network.
///
/// An input may be a variable, `time` or a parameter of the model.
pub fn fit_prescaler<M: Model + Clone>(
    physics: &Simulation<M>,
    data: &Dataset,
    slot: &str,
    options: &Options,
) -> Result<Scaling, TrainError> {
    fit_range(physics, data, slot, options, None)
}

/// [`fit_prescaler`] over the first `horizon` samples of every experiment
/// (the simulations end at the last of them; all for `None`).
pub(crate) fn fit_range<M: Model + Clone>(
    physics: &Simulation<M>,
    data: &Dataset,
    slot: &str,
    options: &Options,
    horizon: Option<usize>,
) -> Result<Scaling, TrainError> {
    data.check::<M>().map_err(TrainError::Data)?;
    let slots = physics.model().structure().slots;
    let info = slots.iter().find(|s| s.name == slot).ok_or_else(|| {
        let valid: Vec<&str> = slots.iter().map(|s| s.name).collect();
        TrainError::Invalid(format!(
            "unknown slot `{slot}`; valid slot names: {}",
            valid.join(", ")
        ))
    })?;
    // Where each input is read: a variable, time, or a parameter.
    enum Source {
        Variable(usize),
        Time,
        Parameter(usize),
    }
    let sources = info
        .inputs
        .iter()
        .map(|name| {
            if let Some(v) = M::VARIABLES.iter().position(|q| q == name) {
                Ok(Source::Variable(v))
            } else if *name == "time" {
                Ok(Source::Time)
            } else if let Some(k) = M::PARAMETERS.iter().position(|q| q == name) {
                Ok(Source::Parameter(k))
            } else {
                Err(TrainError::Invalid(format!(
                    "input `{name}` of slot `{slot}` is not a variable, time or a parameter"
                )))
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n = sources.len();
    let (mut lo, mut hi) = (vec![f64::INFINITY; n], vec![f64::NEG_INFINITY; n]);
    let failed = |source: crate::SimError| TrainError::Failed {
        iteration: 0,
        checkpoints: horizon.unwrap_or(0),
        source: source.into(),
    };
    let mut y = vec![0.0; M::VARIABLES.len()];
    for e in data.experiments() {
        let mut sim = physics.clone();
        for (name, v) in e.parameters() {
            sim.set(name, *v).map_err(failed)?;
        }
        for (name, v) in e.init() {
            sim.set_init(name, *v).map_err(failed)?;
        }
        let times = e.times();
        let t1 = match horizon {
            Some(h) => times[h.clamp(1, times.len()) - 1],
            None => e.t1(),
        };
        let p = sim.parameters();
        let x0 = sim.initial_state(e.t0()).map_err(failed)?;
        let opts = options.clone().save_steps().dense(false);
        let traj = crate::solve(sim.model(), &(), &p, &x0, e.t0(), t1, &opts).map_err(failed)?;
        for k in 0..traj.len() {
            let t = traj.times()[k];
            sim.model()
                .observe(t, traj.saved(k), &p, &(), &mut y)
                .map_err(|source| failed(crate::SimError::Model { t, source }))?;
            for (i, s) in sources.iter().enumerate() {
                let v = match *s {
                    Source::Variable(j) => y[j],
                    Source::Time => t,
                    Source::Parameter(j) => p[j],
                };
                lo[i] = lo[i].min(v);
                hi[i] = hi[i].max(v);
            }
        }
    }
    let (offset, scale) = lo
        .iter()
        .zip(&hi)
        .map(|(&a, &b)| {
            let width = b - a;
            let scale = if width > 0.0 { 2.0 / width } else { 1.0 };
            (0.5 * (a + b), scale)
        })
        .unzip();
    Ok(Scaling { offset, scale })
}
