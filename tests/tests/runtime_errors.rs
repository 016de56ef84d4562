//! Bad runtime calls and failing runs come back as errors that name the
//! time, the variable and the cause: never `Ok` with NaN inside, never a
//! panic (issue 10, defects 7, 12 and 13).

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Scaling};
use modia_runtime::train::{
    Adam, Bounds, Dataset, Experiment, Schedule, Settings, TrainError, Trainer,
};
use modia_runtime::trajectory::Trajectory;
use modia_runtime::{
    CheckpointMse, GradientError, Loss, LossError, Method, Options, Scalar, SimError, Simulation,
    Solver, Wrt, model,
};

model! {
    /// `x = t`; `root = sqrt(2 − x)` is NaN after t = 2 and `pole = 1/(t − 1)`
    /// infinite at t = 1, while the state stays finite.
    pub model Domain {
        var x(init = 0.0), root, pole;
        equations {
            der(x) = 1;
            root = sqrt(2 - x);
            pole = 1 / (time - 1);
        }
    }

    /// `x' = −k (x − cos t)` with `k = 10⁶`: stiff, `x ≈ cos t` after a
    /// transient of 1e-6.
    pub model Stiff {
        param k = 1e6;
        var x(init = 0.0);
        equations { der(x) = -(k * (x - cos(time))); }
    }

    /// `x' = 1`: exact for every method, whatever the step.
    pub model Ramp {
        var x(init = 0.0);
        equations { der(x) = 1; }
    }

    /// `x' = −p x`, with an ANN slot for the rate.
    pub model Rate {
        param p = 1.0;
        var x(init = 1.0), r;
        equations {
            der(x) = -r;
            #[replace_with_ann(rate, inputs = [x])]
            r = p * x;
        }
    }
}

#[test]
fn a_nan_algebraic_variable_at_a_save_point_is_an_error_naming_it() {
    let opts = Options::default().saveat_every(0.75);
    let err = Simulation::new(Domain)
        .simulate(0.0, 3.0, &opts)
        .unwrap_err();
    let text = err.to_string();
    assert!(
        text.starts_with("variable `root` is NaN: an operation outside its domain"),
        "{text}"
    );
    assert!(text.contains("at t = 2.25 "), "{text}");
}

#[test]
fn an_infinite_algebraic_variable_between_save_points_is_an_error_naming_it() {
    // Up to t = 1.5 `root` is finite; `pole` is finite at the save points.
    let opts = Options::default().saveat(vec![0.0, 0.75, 1.5]);
    let sol = Simulation::new(Domain).simulate(0.0, 1.5, &opts).unwrap();
    assert!((sol["pole"][1] + 4.0).abs() < 1e-9, "1/(0.75 − 1) = −4");
    assert!((sol.at("pole", 0.5).unwrap() + 2.0).abs() < 1e-9);
    let text = sol.at("pole", 1.0).unwrap_err().to_string();
    assert!(
        text.starts_with("variable `pole` is infinite: a division by zero"),
        "{text}"
    );
    assert!(text.contains("at t = 1 "), "{text}");
}

#[test]
fn a_nan_input_scaling_offset_is_refused() {
    let net = Mlp::new(&[2, 3, 1], &[Activation::Tanh, Activation::Identity]).unwrap();
    let err = net
        .clone()
        .with_input_scaling(Scaling {
            offset: vec![0.0, f64::NAN],
            scale: vec![1.0, 1.0],
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "the input scaling's offset 1 is NaN; offsets must be finite"
    );
    let err = net
        .with_output_scaling(Scaling {
            offset: vec![0.0],
            scale: vec![f64::INFINITY],
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "the output scaling's scale 0 is inf; scales must be finite and non-zero"
    );
}

#[test]
fn adam_refuses_a_nan_gradient_and_keeps_the_weights() {
    let mut adam = Adam::new(0.1);
    let mut x = [1.0, 2.0];
    adam.update(&mut x, &[0.5, -0.5]).unwrap();
    let before = x;
    let err = adam.update(&mut x, &[0.5, f64::NAN]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "Adam step 2: gradient entry 1 is NaN; the parameters were not changed"
    );
    assert_eq!(x, before);
    assert_eq!(adam.steps(), 1, "the refused step does not count");
    let err = adam.update(&mut x, &[0.5]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "Adam step 2: 1 gradient entries for 2 parameters"
    );
    let err = Adam::new(f64::NAN).update(&mut x, &[0.5, 0.5]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "Adam: the learning rate is NaN; it must be positive and finite"
    );
}

fn decay_data() -> Dataset {
    let times: Vec<f64> = (1..=4).map(|k| 0.25 * k as f64).collect();
    let samples = times.iter().map(|t| vec![Some((-t).exp())]).collect();
    Dataset::new(vec![
        Experiment::new("decay", &["x"], times, samples).unwrap(),
    ])
    .unwrap()
}

/// Trains the `rate` network of [`Rate`] on [`decay_data`].
fn train_rate(threshold: f64, adam: Adam) -> Result<usize, TrainError> {
    let net = Mlp::new(&[1, 4, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(3);
    let mut sim = Simulation::with_slots(Rate, (net,)).unwrap();
    let opts = Options::default();
    let settings = Settings {
        method: Method::Forward { width: 8 },
        schedule: Schedule::Growing {
            initial: 2,
            threshold,
            max_stage_iterations: 50,
        },
        ..Settings::default()
    };
    let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap());
    let data = decay_data();
    Trainer::new(&mut sim, &data, &wrt, &opts, adam)
        .settings(settings)
        .run()
        .map(|t| t.iterations)
}

#[test]
fn training_refuses_invalid_settings_before_any_step() {
    let err = train_rate(f64::NAN, Adam::new(0.01)).unwrap_err();
    assert_eq!(
        err.to_string(),
        "the threshold d_t is NaN; it must be positive and finite"
    );
    let err = train_rate(-1.0, Adam::new(0.01)).unwrap_err();
    assert!(err.to_string().contains("threshold d_t is -1"), "{err}");
    let err = train_rate(0.01, Adam::new(f64::INFINITY)).unwrap_err();
    assert!(matches!(err, TrainError::Invalid(_)), "{err:?}");
    assert_eq!(
        err.to_string(),
        "Adam: the learning rate is inf; it must be positive and finite"
    );
    // Bounds for another number of entries (before they could panic on a resume).
    let mut sim = Simulation::new(Rate);
    let data = decay_data();
    let err = Trainer::new(
        &mut sim,
        &data,
        &Wrt::params(&["p"]),
        &Options::default(),
        Adam::new(0.1),
    )
    .bounds(Bounds::free(2))
    .run()
    .unwrap_err();
    assert_eq!(err.to_string(), "2 bounds were given for 1 trained entries");
}

/// Every method on the physics of [`Rate`] from 0 to 1.
fn every_method() -> [Method; 2] {
    [Method::Forward { width: 1 }, Method::Adjoint]
}

#[test]
fn a_checkpoint_state_that_is_not_a_state_is_an_error_not_a_panic() {
    let sim = Simulation::new(Rate);
    let prob = sim.problem(0.0, 1.0, &Options::default()).unwrap();
    let wrt = Wrt::params(&["p"]);
    for (name, expected) in [(
        "y",
        "unknown variable `y`; valid variable names: x, r, der(x)",
    )] {
        let loss = CheckpointMse::new(&[name], vec![0.5, 1.0], vec![vec![1.0], vec![0.5]]).unwrap();
        for method in every_method() {
            let e = prob.gradient(&loss, &wrt, method).unwrap_err();
            assert_eq!(e.to_string(), expected, "{method:?}");
        }
    }
    // Ragged data cannot be built at all.
    let e = CheckpointMse::new(&["x"], vec![0.5, 1.0], vec![vec![1.0]]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid loss: CheckpointMse has 1 rows of targets for 2 checkpoints"
    );
}

#[test]
fn checkpoint_times_must_increase_and_lie_in_the_span() {
    let err = CheckpointMse::new(&["x"], vec![1.0, 0.5], vec![vec![1.0], vec![0.5]]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid loss: CheckpointMse checkpoint times must increase: time 1 is 0.5, after 1"
    );
    let err =
        CheckpointMse::new(&["x"], vec![0.5, f64::NAN], vec![vec![1.0], vec![0.5]]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid loss: CheckpointMse checkpoint time 1 is NaN"
    );
    let loss = CheckpointMse::new(&["x"], vec![0.5, 2.0], vec![vec![1.0], vec![0.5]]).unwrap();
    let sim = Simulation::new(Rate);
    let prob = sim.problem(0.0, 1.0, &Options::default()).unwrap();
    for method in every_method() {
        let e = prob
            .gradient(&loss, &Wrt::params(&["p"]), method)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid loss: CheckpointMse checkpoint 1 (t = 2) is outside the span [0, 1]"
        );
        assert_eq!(
            e,
            GradientError::Sim(SimError::Loss(LossError::CheckpointOutsideSpan {
                index: 1,
                t: 2.0,
                t0: 0.0,
                t1: 1.0
            }))
        );
    }
}

#[test]
fn bad_targets_and_weights_are_typed_loss_errors() {
    let loss_error = |e: SimError| match e {
        SimError::Loss(e) => e,
        other => panic!("expected a loss error, got {other:?}"),
    };
    let e = CheckpointMse::new(&["x", "r"], vec![0.5], vec![vec![1.0]]).unwrap_err();
    assert_eq!(
        loss_error(e),
        LossError::TargetRowLength {
            row: 0,
            given: 1,
            names: vec!["x".into(), "r".into()]
        }
    );
    let e =
        CheckpointMse::new(&["x"], vec![0.5, 1.0], vec![vec![1.0], vec![f64::NAN]]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid loss: CheckpointMse target of `x` at checkpoint 1 (t = 1) is NaN"
    );
    assert!(matches!(
        loss_error(e),
        LossError::TargetNotFinite { checkpoint: 1, ref variable, .. } if variable == "x"
    ));
    let none = CheckpointMse::with_gaps(&["x"], vec![0.5], vec![vec![None]]).unwrap_err();
    assert_eq!(
        loss_error(none),
        LossError::NoTargets {
            names: vec!["x".into()]
        }
    );
    let loss = CheckpointMse::new(&["x"], vec![0.5], vec![vec![1.0]]).unwrap();
    let e = loss.weighted(&[f64::INFINITY]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid loss: CheckpointMse weight of `x` is inf; it must be finite and not negative"
    );
    assert!(matches!(loss_error(e), LossError::Weight { .. }));
}

#[test]
fn a_stiff_problem_out_of_steps_with_tsit5_suggests_rodas4() {
    let sim = Simulation::new(Stiff);
    let tsit5 = Options::default().max_steps(3000);
    let err = sim.simulate(0.0, 10.0, &tsit5).unwrap_err();
    assert!(
        matches!(err, SimError::MaxSteps { steps: 3000, .. }),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.starts_with("gave up after 3000 steps at t = "),
        "{text}"
    );
    assert!(text.ends_with("the problem is stiff (most steps were limited by the stability of the explicit method, not by its accuracy): try Solver::Rodas4"), "{text}");
    // Rodas4 does it in a few steps.
    let sol = sim
        .simulate(0.0, 10.0, &tsit5.clone().solver(Solver::Rodas4))
        .unwrap();
    assert!(sol.stats().accepted_steps < 300, "{:?}", sol.stats());
    assert!((sol.final_state()[0] - 10f64.cos()).abs() < 1e-5);
    // A non-stiff problem out of steps gets no such hint.
    let text = Simulation::new(Domain)
        .simulate(
            0.0,
            1.5,
            &Options::default().max_steps(2).initial_step(1e-3),
        )
        .unwrap_err()
        .to_string();
    assert_eq!(
        text,
        "gave up after 2 steps at t = 0.011 (raise Options::max_steps)"
    );
}

#[test]
fn a_huge_span_is_integrated() {
    let sol = Simulation::new(Ramp)
        .simulate(0.0, 1e300, &Options::default())
        .unwrap();
    let x = sol.final_state()[0];
    assert!((x - 1e300).abs() <= 1e-10 * 1e300, "x = {x:e}");
    assert_eq!(sol.final_time(), 1e300);
    // A decay over that span runs out of steps at Tsit5's stability limit
    // (h |λ| ≈ 3.5), which is what it is told.
    let err = Simulation::new(Rate)
        .simulate(0.0, 1e300, &Options::default())
        .unwrap_err();
    let text = err.to_string();
    match err {
        SimError::MaxSteps { t, steps, .. } => {
            assert_eq!(steps, 100_000);
            assert!(t > 1e5 && t < 1e6, "t = {t}");
        }
        other => panic!("expected MaxSteps, got {other:?}"),
    }
    assert!(text.ends_with("try Solver::Rodas4"), "{text}");
}

#[test]
fn tiny_and_huge_times_print_in_scientific_notation() {
    let err = Simulation::new(Ramp)
        .simulate(0.0, 1e-295, &Options::default().saveat(vec![2e-295]))
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "invalid options: saveat time 2e-295 is outside the span [0, 1e-295]"
    );
    let sol = Simulation::new(Ramp)
        .simulate(0.0, 1e-295, &Options::default())
        .unwrap();
    assert!((sol.final_state()[0] - 1e-295).abs() < 1e-305);
    let err = sol.at("x", 3e300).unwrap_err();
    assert_eq!(
        err.to_string(),
        "time 3e300 is outside the solved span [0, 1e-295]"
    );
}

/// `sqrt(0 · x(t1))`: 0, but its derivative is 0/0.
struct SqrtOfZero;

impl Loss for SqrtOfZero {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        Ok((traj.final_state()[0] * 0.0).sqrt())
    }
}

#[test]
fn a_nan_gradient_entry_is_an_error_naming_its_direction() {
    let sim = Simulation::new(Rate);
    let prob = sim.problem(0.0, 1.0, &Options::default()).unwrap();
    for method in every_method() {
        let e = prob
            .gradient(&SqrtOfZero, &Wrt::params(&["p"]), method)
            .unwrap_err();
        match &e {
            GradientError::NonFiniteGradient { what, value } => {
                assert_eq!(what, "parameter `p`");
                assert!(value.is_nan());
            }
            other => panic!("expected NonFiniteGradient, got {other:?}"),
        }
        assert!(
            e.to_string().starts_with(
                "the derivative of the loss with respect to parameter `p` is NaN: an operation outside its domain"
            ),
            "{e}"
        );
    }
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    let net = Mlp::new(&[1, 4, 1], &[Activation::Tanh, Activation::Identity]).unwrap();
    vjp_check::check(&Domain, &(), 1);
    vjp_check::check(&Stiff, &(), 2);
    vjp_check::check(&Ramp, &(), 3);
    vjp_check::check(&Rate, &(), 4);
    vjp_check::check(&Rate, &(net,), 5);
}
