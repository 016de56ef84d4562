//! The grey-box vehicle (spec §9): the reference model with its normal-load
//! slot `fxz` computed by the paper's 9-10-10-2 ReLU network.

use crate::experiment::configure;
use crate::{Maneuver, VehicleReference};
use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::{SimError, Simulation};

/// The paper's network (Table 2): 9 inputs, two hidden layers of 10 ReLU
/// units, 2 linear outputs; 232 weights, Glorot-uniform from `seed`.
pub fn paper_network(seed: u64) -> Mlp {
    Mlp::new(&[9, 10, 10, 2], &[Activation::Relu, Activation::Relu, Activation::Identity])
        .expect("the paper's layer sizes are valid")
        .with_seed(seed)
}

/// Weights fitted by regression to the physical normal loads along the
/// reference trajectories (`data/gbm-theta-fitted.json`): a trained point
/// at which the grey-box trajectory is close to the reference.
pub fn fitted_theta() -> Vec<f64> {
    #[derive(serde::Deserialize)]
    struct File {
        theta: Vec<f64>,
    }
    let file: File = serde_json::from_str(include_str!("../data/gbm-theta-fitted.json")).expect("the shipped weights parse");
    file.theta
}

/// The grey-box model driving `maneuver`, with the network's weights `theta`.
pub fn simulation(maneuver: &Maneuver, theta: &[f64]) -> Result<Simulation<VehicleReference, (Mlp,)>, SimError> {
    let mut sim = Simulation::with_slots(VehicleReference, (paper_network(0),))?;
    sim.set_weights(theta)?;
    configure(&mut sim, maneuver)?;
    Ok(sim)
}
