//! The paper's growing-horizon training on the vehicle, its first stages:
//! each fitted horizon is below `d_t`, the horizon grows one checkpoint at
//! a time, and the weights reached fit the trajectory far better than the
//! seeded ones in an independent, tight simulation.

use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::experiment::options;
use gbm_vehicle::grey_box::{checkpoints, paper_loss, paper_network, simulation};
use gbm_vehicle::training::{TrainingSetup, train_paper_network};
use modia_runtime::{CheckpointMse, Method, Slot, Wrt};
use std::ops::ControlFlow;

/// The loss over `loss`'s checkpoints of the grey box with `theta`,
/// simulated at rtol 1e-9.
fn tight_loss(theta: &[f64], loss: &CheckpointMse) -> f64 {
    let sim = simulation(ComponentVehicle, &Maneuver::P1, theta).unwrap();
    let t1 = *loss.times().last().unwrap();
    sim.problem(0.0, t1, &options(&Maneuver::P1, 1e-9, 1e-11, 0.05))
        .unwrap()
        .gradient(loss, &Wrt::default(), Method::Auto)
        .unwrap()
        .value
}

#[test]
fn the_first_stages_fit_their_growing_horizons() {
    // The horizon up to 3.75 s (12 checkpoints).
    let setup = TrainingSetup {
        checkpoints: 12,
        ..TrainingSetup::default()
    };
    let mut evaluations = 0;
    let trained = train_paper_network(&setup, None, |it| {
        evaluations += 1;
        assert!(it.loss.is_finite() && it.d_max.is_finite());
        ControlFlow::Continue(())
    })
    .unwrap();
    let t = &trained.training;
    assert!(t.finished && t.stages.len() == 10, "{:?}", t.stages);
    for (k, stage) in t.stages.iter().enumerate() {
        assert_eq!(stage.horizon, Some(3 + k));
        assert!(stage.d_max < setup.threshold);
    }
    assert_eq!(
        evaluations,
        t.iterations + t.stages.len() + usize::from(!t.finished)
    );
    // Against the seeded network on the last fitted horizon.
    let fitted = t.stages.last().unwrap().horizon.unwrap();
    let loss = paper_loss(&Maneuver::P1, checkpoints()[..fitted].to_vec()).unwrap();
    let before = tight_loss(&paper_network(setup.seed).initial_weights(), &loss);
    let after = tight_loss(&trained.theta, &loss);
    assert!(after < 0.2 * before, "loss {before} -> {after}");
}
