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
/// input that does not vary, which is then only centred).
///
/// An input may be a variable, `time` or a parameter of the model.
pub fn fit_prescaler<M>(
    physics: &Simulation<M>,
    data: &Dataset,
    slot: &str,
    options: &Options,
) -> Result<Scaling, TrainError>
where
    M: Model + Clone + Send + Sync + 'static,
{
    data.check::<M>().map_err(TrainError::Data)?;
    let info = (physics.model().structure().slots.iter())
        .find(|s| s.name == slot)
        .ok_or_else(|| {
            let valid: Vec<&str> = (physics.model().structure().slots.iter())
                .map(|s| s.name)
                .collect();
            TrainError::Invalid(format!(
                "unknown slot `{slot}`; valid slot names: {}",
                valid.join(", ")
            ))
        })?;
    let n = info.inputs.len();
    let (mut lo, mut hi) = (vec![f64::INFINITY; n], vec![f64::NEG_INFINITY; n]);
    let failed = |source: crate::SimError| TrainError::Failed {
        iteration: 0,
        checkpoints: 0,
        source: source.into(),
    };
    for e in data.experiments() {
        let mut sim = physics.clone();
        for (name, v) in e.parameters() {
            sim.set(name, *v).map_err(failed)?;
        }
        for (name, v) in e.init() {
            sim.set_init(name, *v).map_err(failed)?;
        }
        let sol = sim
            .simulate(e.t0(), e.t1(), &options.clone().save_steps())
            .map_err(failed)?;
        let p = sim.parameters();
        for (i, name) in info.inputs.iter().enumerate() {
            let values: Vec<f64> = if let Some(v) = sol.get(name) {
                v.to_vec()
            } else if *name == "time" {
                sol.t().to_vec()
            } else if let Some(k) = M::PARAMETERS.iter().position(|q| q == name) {
                vec![p[k]]
            } else {
                return Err(TrainError::Invalid(format!(
                    "input `{name}` of slot `{slot}` is not a variable, time or a parameter"
                )));
            };
            for v in values {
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
