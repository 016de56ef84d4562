//! The grey-box vehicle (spec §9): the reference model with its normal-load
//! slot computed by the paper's 9-10-10-2 ReLU network.

use crate::Maneuver;
use crate::experiment::{configure, maneuver_parameters};
use modia_runtime::CheckpointMse;
use modia_runtime::ann::{Activation, FixedMlp, Mlp};
use modia_runtime::train::Experiment;
use modia_runtime::{Model, SimError, Simulation};
use std::error::Error;

/// The normal-load slot of the experiment's model
/// ([`ComponentVehicle`](crate::components::ComponentVehicle)), which the
/// paper's network fills (the flat [`crate::VehicleReference`] calls it `fxz`).
pub const SLOT: &str = "load.fxz";

/// The paper's network (Table 2): 9 inputs, two hidden layers of 10 ReLU
/// units, 2 linear outputs; 232 weights, Glorot-uniform from `seed`.
pub fn paper_network(seed: u64) -> Mlp {
    Mlp::new(
        &[9, 10, 10, 2],
        &[Activation::Relu, Activation::Relu, Activation::Identity],
    )
    .expect("the paper's layer sizes are valid")
    .with_seed(seed)
}

/// The paper's network with its widths fixed at compile time, as the
/// grey-box model's slot evaluates it (the same arithmetic as
/// [`paper_network`]'s [`Mlp`], with the layers in arrays).
pub type PaperNetwork = FixedMlp<9, 10, 2>;

/// Weights fitted by regression to the physical normal loads along the
/// reference trajectories (`data/gbm-theta-fitted.json`): a trained point
/// at which the grey-box trajectory is close to the reference.
pub fn fitted_theta() -> Vec<f64> {
    #[derive(serde::Deserialize)]
    struct File {
        theta: Vec<f64>,
    }
    let file: File = serde_json::from_str(include_str!("../data/gbm-theta-fitted.json"))
        .expect("the shipped weights parse");
    file.theta
}

/// The grey box `model` (the experiment's
/// [`ComponentVehicle`](crate::components::ComponentVehicle) or the flat
/// [`crate::VehicleReference`]) driving `maneuver`, with the paper's
/// network of weights `theta` in its one slot.
pub fn simulation<M: Model>(
    model: M,
    maneuver: &Maneuver,
    theta: &[f64],
) -> Result<Simulation<M, (PaperNetwork,)>, SimError> {
    let net = PaperNetwork::new(paper_network(0)).expect("the paper's network is 9-10-10-2");
    let mut sim = Simulation::with_slots(model, (net,))?;
    sim.set_weights(theta)?;
    configure(&mut sim, maneuver)?;
    Ok(sim)
}

/// The paper's checkpoints `C_final`: `10/32 · k` s for `k = 1..=32` (spec §9.2).
pub fn checkpoints() -> Vec<f64> {
    (1..=32).map(|k| 10.0 / 32.0 * k as f64).collect()
}

/// The paper's loss (spec §9.2): the MSE of x and y at `checkpoints`
/// against the reference model on `maneuver`, simulated at tight tolerance.
pub fn paper_loss(maneuver: &Maneuver, checkpoints: Vec<f64>) -> Result<CheckpointMse, SimError> {
    let t1 = checkpoints.iter().copied().fold(0.0, f64::max);
    let opts = crate::experiment::options(maneuver, 1e-10, 1e-12, 0.05)
        .dense(false)
        .saveat(checkpoints.clone());
    let reference = crate::experiment::simulation(maneuver)?.simulate(0.0, t1, &opts)?;
    let names = ["x", "y"];
    let targets = (0..checkpoints.len())
        .map(|k| names.iter().map(|&s| reference[s][k]).collect())
        .collect();
    CheckpointMse::new(&names, checkpoints, targets)
}

/// The training data of `maneuver` as a dataset's experiment `name`: the
/// reference x and y at the paper's 32 checkpoints ([`paper_loss`]), with
/// the maneuver's parameters as overrides.
pub fn paper_experiment(name: &str, maneuver: &Maneuver) -> Result<Experiment, Box<dyn Error>> {
    let loss = paper_loss(maneuver, checkpoints())?;
    let names: Vec<&str> = loss.names().iter().map(String::as_str).collect();
    let mut e = Experiment::new(name, &names, loss.times().to_vec(), loss.targets().to_vec())?;
    for (p, v) in maneuver_parameters(maneuver) {
        e = e.with_parameter(p, v)?;
    }
    Ok(e)
}
