//! Training an ANN slot on a trajectory by the growing horizon with Adam.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::train::{Adam, GrowingHorizon, Setup, TrainError, train};
use modia_runtime::{CheckpointMse, Method, Options, Simulation, Wrt, model};
use std::ops::ControlFlow;

model! {
    /// First-order decay whose rate law `r = k x` is in question.
    pub model Decay {
        param k = 0.8;
        var x(init = 2.0), r;
        equations {
            der(x) = -r;
            #[replace_with_ann(rate, inputs = [x])]
            r = k * x;
        }
    }
}

/// The measured trajectory: the physics' analytic solution.
fn data() -> CheckpointMse {
    let times: Vec<f64> = (1..=12).map(|k| 0.25 * k as f64).collect();
    let targets = times.iter().map(|t| vec![2.0 * (-0.8 * t).exp()]).collect();
    CheckpointMse::new(&["x"], times, targets).unwrap()
}

fn network() -> Mlp {
    Mlp::new(&[1, 8, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(1)
}

/// Simulations from t = 0 with gradients by `method`.
fn setup(options: &Options, method: Method) -> Setup<'_> {
    Setup {
        t0: 0.0,
        options,
        method,
    }
}

/// One stage over the whole trajectory with a threshold it never reaches:
/// it ends after `max_stage_iterations` steps.
fn unreachable(max_stage_iterations: usize) -> GrowingHorizon {
    GrowingHorizon {
        data: data(),
        initial: 12,
        threshold: 1e-9,
        max_stage_iterations,
    }
}

#[test]
fn the_growing_horizon_fits_the_whole_trajectory_stage_by_stage() {
    // With either kind of gradient.
    for method in [Method::Forward { width: 8 }, Method::Adjoint] {
        fits_stage_by_stage(method);
    }
}

fn fits_stage_by_stage(method: Method) {
    let mut sim = Simulation::with_slots(Decay, (network(),)).unwrap();
    let opts = Options::default().rtol(1e-8).atol(1e-10);
    let setup = setup(&opts, method);
    let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap());
    let horizon = GrowingHorizon {
        data: data(),
        initial: 2,
        threshold: 0.01,
        max_stage_iterations: 3000,
    };
    let mut evaluations = 0;
    let training = train(
        &mut sim,
        &setup,
        &wrt,
        &horizon,
        &mut Adam::new(0.02),
        |_| {
            evaluations += 1;
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert!(training.finished, "{method:?}: {training:?}");
    // One stage per horizon from 2 to 12 checkpoints, in order, each below d_t.
    let sizes: Vec<usize> = training.stages.iter().map(|s| s.checkpoints).collect();
    assert_eq!(sizes, (2..=12).collect::<Vec<_>>());
    assert!(training.stages.iter().all(|s| s.d_max < 0.01));
    assert_eq!(training.stages[10].horizon, 3.0);
    assert_eq!(
        training.iterations,
        training.stages.iter().map(|s| s.iterations).sum::<usize>()
    );
    assert_eq!(evaluations, training.iterations + training.stages.len());
    assert!(training.iterations > 0);
    // The physical parameter is untouched; the trained network reproduces
    // the trajectory in an independent simulation.
    let p = sim.parameters();
    assert_eq!(p[0], 0.8);
    let mut trained = Simulation::with_slots(Decay, (network(),)).unwrap();
    trained.set_weights(&p[1..]).unwrap();
    let sol = trained
        .simulate(0.0, 3.0, &opts.clone().saveat(data().times().to_vec()))
        .unwrap();
    for (k, row) in data().targets().iter().enumerate() {
        assert!((sol["x"][k] - row[0].unwrap()).abs() < 0.011, "{k}: {}", sol["x"][k]);
    }
}

#[test]
fn a_stage_that_does_not_converge_ends_the_training_unfinished() {
    let mut sim = Simulation::with_slots(Decay, (network(),)).unwrap();
    let before = sim.parameters();
    let opts = Options::default();
    let setup = setup(&opts, Method::Forward { width: 8 });
    let horizon = unreachable(5);
    let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap());
    let training = train(
        &mut sim,
        &setup,
        &wrt,
        &horizon,
        &mut Adam::new(0.01),
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert!(!training.finished && training.stages.is_empty());
    assert_eq!((training.iterations, training.last.checkpoints), (5, 12));
    assert_ne!(sim.parameters(), before);
    // Initial values are not parameters.
    let err = train(
        &mut sim,
        &setup,
        &Wrt::init(&["x"]),
        &horizon,
        &mut Adam::new(0.01),
        |_| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(
        matches!(err, TrainError::Invalid(ref m) if m.contains("`x`")),
        "{err}"
    );
}

#[test]
fn an_observer_can_stop_the_training_with_the_parameters_it_saw() {
    let fresh = || Simulation::with_slots(Decay, (network(),)).unwrap();
    let opts = Options::default();
    let setup = setup(&opts, Method::Adjoint);
    let horizon = unreachable(100);
    let wrt = Wrt::param_range(fresh().slot_weights("rate").unwrap());
    // Stopped at the third evaluation, after two steps...
    let mut stopped = fresh();
    let mut seen = Vec::new();
    let training = train(
        &mut stopped,
        &setup,
        &wrt,
        &horizon,
        &mut Adam::new(0.01),
        |it| {
            seen.push(it.iteration);
            if it.iteration == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )
    .unwrap();
    assert_eq!(seen, [0, 1, 2]);
    assert!(!training.finished && training.stages.is_empty());
    assert_eq!((training.iterations, training.last.iteration), (2, 2));
    // ... it holds the parameters of that evaluation: those a run limited
    // to two steps per stage ends with.
    let mut limited = fresh();
    let two_steps = unreachable(2);
    let reference = train(
        &mut limited,
        &setup,
        &wrt,
        &two_steps,
        &mut Adam::new(0.01),
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert_eq!(reference.last, training.last);
    assert_eq!(limited.parameters(), stopped.parameters());
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Decay, &(), 1);
    vjp_check::check(&Decay, &(network(),), 2);
}
