//! Training an ANN slot on a trajectory by the growing horizon with Adam.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::train::{
    Adam, Dataset, Experiment, Schedule, Settings, TrainError, Trainer, Training,
};
use modia_runtime::{Method, Options, Simulation, Wrt, model};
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
fn times() -> Vec<f64> {
    (1..=12).map(|k| 0.25 * k as f64).collect()
}

fn data() -> Dataset {
    let samples = times()
        .iter()
        .map(|t| vec![Some(2.0 * (-0.8 * t).exp())])
        .collect();
    Dataset::new(vec![
        Experiment::new("decay", &["x"], times(), samples).unwrap(),
    ])
    .unwrap()
}

fn network() -> Mlp {
    Mlp::new(&[1, 8, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(1)
}

/// The growing horizon from `initial` samples with gradients by `method`.
fn growing(
    method: Method,
    initial: usize,
    threshold: f64,
    max_stage_iterations: usize,
) -> Settings {
    Settings {
        method,
        schedule: Schedule::Growing {
            initial,
            threshold,
            max_stage_iterations,
        },
        ..Settings::default()
    }
}

/// Trains the network of `sim` with `settings` and Adam at `rate`,
/// observing every evaluation.
fn run(
    sim: &mut Simulation<Decay, (Mlp,)>,
    settings: Settings,
    rate: f64,
    wrt: &Wrt,
    observe: impl FnMut(&modia_runtime::train::Iteration) -> ControlFlow<()>,
) -> Result<Training, TrainError> {
    let opts = Options::default().rtol(1e-8).atol(1e-10);
    let data = data();
    Trainer::new(sim, &data, wrt, &opts, Adam::new(rate))
        .settings(settings)
        .observe(observe)
        .run()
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
    let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap());
    let mut evaluations = 0;
    let training = run(&mut sim, growing(method, 2, 0.01, 3000), 0.02, &wrt, |_| {
        evaluations += 1;
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(training.finished, "{method:?}: {training:?}");
    // One stage per horizon from 2 to 12 samples, in order, each below d_t.
    let sizes: Vec<Option<usize>> = training.stages.iter().map(|s| s.horizon).collect();
    assert_eq!(sizes, (2..=12).map(Some).collect::<Vec<_>>());
    assert!(training.stages.iter().all(|s| s.d_max < 0.01));
    assert_eq!(
        training.iterations,
        training.stages.iter().map(|s| s.iterations).sum::<usize>()
    );
    assert_eq!(evaluations, training.iterations + training.stages.len());
    assert!(training.iterations > 0);
    assert_eq!(training.record.stages, training.stages);
    assert_eq!(training.record.trained.len(), 25);
    // The physical parameter is untouched; the trained network reproduces
    // the trajectory in an independent simulation.
    let p = sim.parameters();
    assert_eq!(p[0], 0.8);
    let mut trained = Simulation::with_slots(Decay, (network(),)).unwrap();
    trained.set_weights(&p[1..]).unwrap();
    let opts = Options::default().rtol(1e-8).atol(1e-10);
    let sol = trained.simulate(0.0, 3.0, &opts.saveat(times())).unwrap();
    for (k, t) in times().iter().enumerate() {
        let x = 2.0 * (-0.8 * t).exp();
        assert!((sol["x"][k] - x).abs() < 0.011, "{k}: {}", sol["x"][k]);
    }
}

#[test]
fn a_stage_that_does_not_converge_ends_the_training_unfinished() {
    let mut sim = Simulation::with_slots(Decay, (network(),)).unwrap();
    let before = sim.parameters();
    let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap());
    let settings = growing(Method::Forward { width: 8 }, 12, 1e-9, 5);
    let training = run(&mut sim, settings.clone(), 0.01, &wrt, |_| {
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(!training.finished && training.stages.is_empty());
    assert_eq!((training.iterations, training.last.horizon), (5, Some(12)));
    assert_ne!(sim.parameters(), before);
    // Initial values are not parameters.
    let err = run(&mut sim, settings, 0.01, &Wrt::init(&["x"]), |_| {
        ControlFlow::Continue(())
    })
    .unwrap_err();
    assert!(
        matches!(err, TrainError::Invalid(ref m) if m.contains("`x`")),
        "{err}"
    );
}

#[test]
fn an_observer_can_stop_the_training_with_the_parameters_it_saw() {
    let fresh = || Simulation::with_slots(Decay, (network(),)).unwrap();
    let wrt = Wrt::param_range(fresh().slot_weights("rate").unwrap());
    // Stopped at the third evaluation, after two steps...
    let mut stopped = fresh();
    let mut seen = Vec::new();
    let training = run(
        &mut stopped,
        growing(Method::Adjoint, 12, 1e-9, 100),
        0.01,
        &wrt,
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
    assert!(!training.finished && training.interrupted && training.stages.is_empty());
    assert_eq!((training.iterations, training.last.iteration), (2, 2));
    // ... it holds the parameters of that evaluation: those a run limited
    // to two steps per stage ends with.
    let mut limited = fresh();
    let reference = run(
        &mut limited,
        growing(Method::Adjoint, 12, 1e-9, 2),
        0.01,
        &wrt,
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
