//! Training on measured data: parameter estimation from noisy CSV files
//! of several experiments (L-BFGS and Adam), a network learning a damper
//! law, multiple shooting, the prescaler, and runs that resume exactly.

use modia_runtime::ann::{Activation, Mlp, Physics, Prescaled};
use modia_runtime::train::{
    Adam, Bound, Bounds, Dataset, Experiment, Fit, Interrupt, Lbfgs, LearningRate, Schedule,
    Settings, Shooting, TrainError, Trainer, fit_prescaler,
};
use modia_runtime::{Method, Model, Options, Simulation, Slots, Wrt, model};
use nalgebra::DMatrix;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

model! {
    /// A first-order lag driven by a step of height `u`.
    pub model Lag {
        param T = 0.8, k = 2.0, u = 1.0;
        var y(init = 0.0);
        equations { T * der(y) = k * u - y; }
    }
}

model! {
    /// A mass on a spring and a damper, pushed by a constant force `F`.
    pub model Msd {
        param m = 1.0, c = 4.0, d = 0.6, F = 0.0;
        var x(init = 0.0), v(init = 0.0);
        equations {
            der(x) = v;
            m * der(v) = F - c * x - d * v;
        }
    }
}

model! {
    /// A mass slowed by a quadratic damper `f = cq·v·|v|` and a spring.
    pub model Quadratic {
        param m = 1.0, cq = 0.8, c = 2.0;
        var x(init = 1.0), v(init = 0.0), f;
        equations {
            der(x) = v;
            m * der(v) = -c * x - f;
            #[replace_with_ann(damper, inputs = [v])]
            f = cq * v * abs(v);
        }
    }
}

model! {
    /// The harmonic oscillator of frequency `w`.
    pub model Spring {
        param w = 1.0;
        var x(init = 1.0), v(init = 0.0);
        equations {
            der(x) = v;
            der(v) = -(w * w) * x;
        }
    }
}

/// A fresh folder for one test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("modia-train-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Gaussian noise from a fixed seed (Box–Muller on a 64-bit LCG).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self, sigma: f64) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        sigma * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// One experiment: parameter overrides and initial values.
type Setup = (
    &'static str,
    Vec<(&'static str, f64)>,
    Vec<(&'static str, f64)>,
);

/// Simulates `sim` (the truth) for each experiment, samples `measured`
/// every `dt` up to `t1` with noise `sigma`, writes one CSV per experiment
/// and a manifest with the overrides into `dir`; returns the manifest.
fn write_noisy<M>(
    sim: &Simulation<M>,
    experiments: &[Setup],
    measured: &[&str],
    dt: f64,
    t1: f64,
    sigma: f64,
    dir: &Path,
) -> PathBuf
where
    M: Model + Clone + Send + Sync + 'static,
{
    let mut noise = Noise(7);
    let mut entries = Vec::new();
    for (name, params, init) in experiments {
        let mut truth = sim.clone();
        for (p, v) in params {
            truth.set(p, *v).unwrap();
        }
        for (s, v) in init {
            truth.set_init(s, *v).unwrap();
        }
        let opts = Options::default().rtol(1e-11).atol(1e-13).saveat_every(dt);
        let sol = truth.simulate(0.0, t1, &opts).unwrap();
        let clean = Experiment::from_solution(name, &sol, measured).unwrap();
        let times = clean.times()[1..].to_vec();
        let samples = clean.samples()[1..]
            .iter()
            .map(|row| {
                row.iter()
                    .map(|v| v.map(|v| v + noise.normal(sigma)))
                    .collect()
            })
            .collect();
        let file = format!("{name}.csv");
        Experiment::new(name, measured, times, samples)
            .unwrap()
            .write_csv(&dir.join(&file))
            .unwrap();
        let object = |pairs: &Vec<(&str, f64)>| {
            let fields: Vec<String> = pairs
                .iter()
                .map(|(n, v)| format!("\"{n}\": {v:?}"))
                .collect();
            format!("{{{}}}", fields.join(", "))
        };
        entries.push(format!(
            "{{\"name\": \"{name}\", \"file\": \"{file}\", \"parameters\": {}, \"init\": {}}}",
            object(params),
            object(init)
        ));
    }
    let manifest = dir.join("manifest.json");
    std::fs::write(
        &manifest,
        format!("{{\"experiments\": [{}]}}", entries.join(",\n")),
    )
    .unwrap();
    manifest
}

/// The standard deviations of least-squares estimates of `names` from
/// samples of `measured` with noise `sigma`: `σ·sqrt(diag((JᵀJ)⁻¹))`, with
/// `J` the sensitivities of the samples at the truth.
fn noise_implied_accuracy<M>(
    sim: &Simulation<M>,
    data: &Dataset,
    names: &[&str],
    sigma: f64,
) -> Vec<f64>
where
    M: Model + Clone + Sync,
{
    let np = names.len();
    let mut jtj = DMatrix::<f64>::zeros(np, np);
    for e in data.experiments() {
        let mut s = sim.clone();
        for (p, v) in e.parameters() {
            s.set(p, *v).unwrap();
        }
        for (x, v) in e.init() {
            s.set_init(x, *v).unwrap();
        }
        let opts = Options::default()
            .rtol(1e-10)
            .atol(1e-12)
            .saveat(e.times().to_vec());
        let sens = s
            .problem(0.0, e.times()[e.times().len() - 1], &opts)
            .unwrap()
            .trajectory_sensitivities(&Wrt::params(names))
            .unwrap();
        for (k, m) in sens.sensitivities.iter().enumerate() {
            for (j, name) in e.variables().iter().enumerate() {
                if e.samples()[k][j].is_none() {
                    continue;
                }
                let i = M::STATES.iter().position(|s| s == name).unwrap();
                let row = m.row(i);
                jtj += row.transpose() * row;
            }
        }
    }
    let inverse = jtj.try_inverse().expect("the parameters are identifiable");
    (0..np).map(|a| sigma * inverse[(a, a)].sqrt()).collect()
}

/// Estimates `names` of `sim` (started 50 % off the truth `truth`) on the
/// dataset of `manifest`, by L-BFGS and by Adam, positive by bounds, and
/// checks both against the noise-implied accuracy.
fn estimate<M>(sim: &Simulation<M>, manifest: &Path, names: &[&str], truth: &[f64], sigma: f64)
where
    M: Model + Clone + Send + Sync + 'static,
{
    let data = Dataset::read_manifest(manifest).unwrap();
    assert_eq!(data.experiments().len(), 3);
    let accuracy = noise_implied_accuracy(sim, &data, names, sigma);
    let opts = Options::default().rtol(1e-10).atol(1e-12);
    let wrt = Wrt::params(names);
    let start = |sim: &Simulation<M>| {
        let mut s = sim.clone();
        for (n, v) in names.iter().zip(truth) {
            s.set(n, 1.5 * v).unwrap();
        }
        s
    };
    let positive = || Bounds::new(vec![Bound::Lower(0.0); names.len()]).unwrap();
    let index = |n: &str| M::PARAMETERS.iter().position(|p| *p == n).unwrap();
    let check = |how: &str, s: &Simulation<M>| {
        let p = s.parameters();
        for ((n, t), a) in names.iter().zip(truth).zip(&accuracy) {
            let e = p[index(n)];
            assert!(
                (e - t).abs() <= 5.0 * a,
                "{how}: {n} = {e}, truth {t}, noise-implied accuracy {a}"
            );
        }
    };
    let mut by_lbfgs = start(sim);
    let settings = Settings {
        method: Method::Forward { width: 2 },
        schedule: Schedule::Whole {
            iterations: 200,
            tolerance: 1e-9,
        },
        ..Settings::default()
    };
    let lbfgs = Trainer::new(&mut by_lbfgs, &data, &wrt, &opts, Lbfgs::new())
        .settings(settings.clone())
        .bounds(positive())
        .run()
        .unwrap();
    assert!(lbfgs.finished, "L-BFGS: {:?}", lbfgs.last);
    check("L-BFGS", &by_lbfgs);
    let mut by_adam = start(sim);
    let adam = Adam::new(0.05).schedule(LearningRate::Exponential { decay: 0.99 });
    let settings = Settings {
        schedule: Schedule::Whole {
            iterations: 600,
            tolerance: 1e-7,
        },
        ..settings
    };
    Trainer::new(&mut by_adam, &data, &wrt, &opts, adam)
        .settings(settings)
        .bounds(positive())
        .run()
        .unwrap();
    check("Adam", &by_adam);
}

#[test]
fn a_time_constant_and_a_gain_are_recovered_from_noisy_csv_files() {
    let dir = folder("lag");
    let sim = Simulation::new(Lag);
    let experiments: [Setup; 3] = [
        ("step1", vec![("u", 1.0)], vec![]),
        ("step2", vec![("u", 2.0)], vec![("y", 1.0)]),
        ("step3", vec![("u", -0.5)], vec![("y", 0.5)]),
    ];
    let manifest = write_noisy(&sim, &experiments, &["y"], 0.1, 4.0, 0.02, &dir);
    estimate(&sim, &manifest, &["T", "k"], &[0.8, 2.0], 0.02);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn spring_and_damper_constants_are_recovered_from_noisy_csv_files() {
    let dir = folder("msd");
    let sim = Simulation::new(Msd);
    let experiments: [Setup; 3] = [
        ("push", vec![("F", 1.0)], vec![]),
        ("release", vec![], vec![("x", 0.5)]),
        ("kick", vec![("F", -0.5)], vec![("v", 1.0)]),
    ];
    let manifest = write_noisy(&sim, &experiments, &["x"], 0.1, 6.0, 0.005, &dir);
    estimate(&sim, &manifest, &["c", "d"], &[4.0, 0.6], 0.005);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Three experiments of the quadratic damper, sampled every 0.1 s to 4 s.
fn damper_data() -> Dataset {
    let physics = Simulation::new(Quadratic);
    let runs = [("a", 1.0, 0.0), ("b", -0.5, 1.5), ("c", 0.0, -2.0)];
    let experiments = runs
        .iter()
        .map(|&(name, x, v)| {
            let mut s = physics.clone();
            s.set_init("x", x).unwrap().set_init("v", v).unwrap();
            let opts = Options::default().rtol(1e-10).atol(1e-12).saveat_every(0.1);
            let sol = s.simulate(0.0, 4.0, &opts).unwrap();
            Experiment::from_solution(name, &sol, &["x", "v"])
                .unwrap()
                .with_init("x", x)
                .unwrap()
                .with_init("v", v)
                .unwrap()
        })
        .collect();
    Dataset::new(experiments).unwrap()
}

fn damper_net() -> Prescaled<Mlp> {
    Prescaled(
        Mlp::new(&[1, 8, 1], &[Activation::Tanh, Activation::Identity])
            .unwrap()
            .with_seed(3),
    )
}

#[test]
fn a_network_learns_a_quadratic_damper_law_from_three_experiments() {
    let data = damper_data();
    let opts = Options::default().rtol(1e-8).atol(1e-10);
    let mut sim = Simulation::with_slots(Quadratic, (damper_net(),)).unwrap();
    let scaling = fit_prescaler(&Simulation::new(Quadratic), &data, "damper", &opts).unwrap();
    sim.set_prescaler("damper", &scaling).unwrap();
    // A validation trajectory not in the training set.
    let validation = |sim: &Simulation<Quadratic, (Prescaled<Mlp>,)>| {
        let mut s = sim.clone();
        s.set_init("x", 0.7).unwrap().set_init("v", 1.0).unwrap();
        s.simulate(0.0, 4.0, &opts.clone().saveat_every(0.05))
            .unwrap()
    };
    let mut truth = Simulation::new(Quadratic);
    truth
        .set_init("x", 0.7)
        .unwrap()
        .set_init("v", 1.0)
        .unwrap();
    let reference = truth
        .simulate(0.0, 4.0, &opts.clone().saveat_every(0.05))
        .unwrap();
    let error = |sol: &modia_runtime::Solution| {
        (0..sol.len())
            .map(|k| (sol["x"][k] - reference["x"][k]).abs())
            .fold(0.0, f64::max)
    };
    let before = error(&validation(&sim));
    let wrt = Wrt::param_range(sim.slot_weights("damper").unwrap());
    let settings = Settings {
        method: Method::Adjoint,
        fit: Fit::Normalised,
        schedule: Schedule::Whole {
            iterations: 400,
            tolerance: 1e-9,
        },
        ..Settings::default()
    };
    Trainer::new(&mut sim, &data, &wrt, &opts, Lbfgs::new())
        .settings(settings)
        .run()
        .unwrap();
    let trained = validation(&sim);
    let after = error(&trained);
    assert!(
        after * 100.0 <= before,
        "x error {before} before, {after} after"
    );
    // The network's output along the validation trajectory is the law.
    for k in 0..trained.len() {
        let v = trained["v"][k];
        let law = 0.8 * v * v.abs();
        assert!(
            (trained["f"][k] - law).abs() < 0.02,
            "t = {}: f = {} against {law}",
            trained.t()[k],
            trained["f"][k]
        );
    }
}

#[test]
fn the_prescaler_maps_the_training_range_to_the_unit_interval() {
    let data = damper_data();
    let opts = Options::default().rtol(1e-9).atol(1e-11);
    let physics = Simulation::new(Quadratic);
    let scaling = fit_prescaler(&physics, &data, "damper", &opts).unwrap();
    // The range of v over every step of every experiment, by hand.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for e in data.experiments() {
        let mut s = physics.clone();
        for (x, v) in e.init() {
            s.set_init(x, *v).unwrap();
        }
        let sol = s.simulate(0.0, 4.0, &opts.clone().save_steps()).unwrap();
        for &v in &sol["v"] {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let map = |v: f64| (v - scaling.offset[0]) * scaling.scale[0];
    assert!((map(lo) + 1.0).abs() < 1e-12 && (map(hi) - 1.0).abs() < 1e-12);
    // The map is stored with the weights, by name, and not trained.
    let mut sim = Simulation::with_slots(Quadratic, (damper_net(),)).unwrap();
    sim.set_prescaler("damper", &scaling).unwrap();
    let names = sim.parameter_names();
    let n = Quadratic::PARAMETERS.len();
    assert_eq!(names[n], "damper.prescaler.offset[1]");
    assert_eq!(names[n + 1], "damper.prescaler.scale[1]");
    assert_eq!(
        sim.parameters()[n..n + 2],
        [scaling.offset[0], scaling.scale[0]]
    );
    assert_eq!(sim.slot_weights("damper").unwrap().start, n + 2);
    // Behind the physics it changes nothing: the same loss to the bit.
    let mut wrapped = Simulation::with_slots(Quadratic, (Prescaled(Physics::new(1, 1)),)).unwrap();
    wrapped.set_prescaler("damper", &scaling).unwrap();
    let plain = dataset_loss(&physics, &data, &opts);
    let scaled = dataset_loss(&wrapped, &data, &opts);
    assert_eq!(plain, scaled);
}

#[test]
fn a_refit_between_stages_widens_the_map_and_keeps_the_loss() {
    // A threshold every stage meets at once: no steps, only refits.
    let data = damper_data();
    let opts = Options::default().rtol(1e-9).atol(1e-11);
    let mut sim = Simulation::with_slots(Quadratic, (damper_net(),)).unwrap();
    let first = fit_prescaler(&Simulation::new(Quadratic), &data, "damper", &opts).unwrap();
    sim.set_prescaler("damper", &first).unwrap();
    let before = dataset_loss(&sim, &data, &opts);
    let wrt = Wrt::param_range(sim.slot_weights("damper").unwrap());
    let settings = Settings {
        method: Method::Forward { width: 8 },
        schedule: Schedule::Growing {
            initial: 3,
            threshold: 1e9,
            max_stage_iterations: 5,
        },
        refit_prescaler: Some("damper".into()),
        ..Settings::default()
    };
    let training = Trainer::new(&mut sim, &data, &wrt, &opts, Adam::new(0.01))
        .settings(settings)
        .run()
        .unwrap();
    assert!(training.finished && training.iterations == 0);
    assert_eq!(training.stages.len(), 41 - 3 + 1);
    // The last refit covers every sample: the map of the whole data.
    let n = Quadratic::PARAMETERS.len();
    let p = sim.parameters();
    assert!((p[n] - first.offset[0]).abs() < 1e-12 && (p[n + 1] - first.scale[0]).abs() < 1e-12);
    // The network absorbed every change: the same loss.
    assert!(
        (training.last.loss - before).abs() <= 1e-10 * before,
        "{} vs {before}",
        training.last.loss
    );
    // A slot without an input map cannot be refitted.
    let mut plain = Simulation::with_slots(
        Quadratic,
        (Mlp::new(&[1, 4, 1], &[Activation::Tanh, Activation::Identity]).unwrap(),),
    )
    .unwrap();
    let wrt = Wrt::param_range(plain.slot_weights("damper").unwrap());
    let settings = Settings {
        schedule: Schedule::Growing {
            initial: 3,
            threshold: 1e9,
            max_stage_iterations: 5,
        },
        refit_prescaler: Some("damper".into()),
        ..Settings::default()
    };
    let err = Trainer::new(&mut plain, &data, &wrt, &opts, Adam::new(0.01))
        .settings(settings)
        .run()
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "slot `damper` has no input map to refit (wrap its network in ann::Prescaled)"
    );
}

/// The MSE of `sim` over `data` (one evaluation of a run without steps).
fn dataset_loss<M: Model + Clone + Sync, S: Slots + Clone + Sync>(
    sim: &Simulation<M, S>,
    data: &Dataset,
    opts: &Options,
) -> f64 {
    let mut s = sim.clone();
    let settings = Settings {
        schedule: Schedule::Whole {
            iterations: 0,
            tolerance: 0.0,
        },
        method: Method::Forward { width: 1 },
        ..Settings::default()
    };
    Trainer::new(&mut s, data, &Wrt::default(), opts, Adam::new(0.1))
        .settings(settings)
        .run()
        .unwrap()
        .last
        .loss
}

/// Ten periods of the oscillator at w = 1, x measured every 0.25 s.
fn oscillation() -> Dataset {
    let opts = Options::default()
        .rtol(1e-11)
        .atol(1e-13)
        .saveat_every(0.25);
    let sol = Simulation::new(Spring).simulate(0.0, 60.0, &opts).unwrap();
    let e = Experiment::from_solution("swing", &sol, &["x"]).unwrap();
    Dataset::new(vec![e]).unwrap()
}

#[test]
fn multiple_shooting_fits_a_frequency_that_single_shooting_misses() {
    let data = oscillation();
    let opts = Options::default().rtol(1e-9).atol(1e-11);
    let wrt = Wrt::params(&["w"]);
    let fit = |shooting: Option<Shooting>| {
        let mut sim = Simulation::new(Spring);
        sim.set("w", 1.3).unwrap();
        let settings = Settings {
            method: Method::Adjoint,
            schedule: Schedule::Whole {
                iterations: 300,
                tolerance: 1e-10,
            },
            shooting,
            ..Settings::default()
        };
        let t = Trainer::new(&mut sim, &data, &wrt, &opts, Lbfgs::new())
            .settings(settings)
            .run()
            .unwrap();
        (sim.parameters()[0], t)
    };
    let (single, _) = fit(None);
    assert!(
        (single - 1.0).abs() > 0.05,
        "single shooting found w = {single}"
    );
    let (multiple, t) = fit(Some(Shooting {
        segments: 24,
        penalty: 10.0,
        from_physics: false,
    }));
    assert!(
        (multiple - 1.0).abs() < 1e-6,
        "multiple shooting found w = {multiple} after {} steps ({:?})",
        t.iterations,
        t.last
    );
    assert!(
        t.last.defect < 1e-5,
        "segments do not join: {}",
        t.last.defect
    );
}

#[test]
fn sigint_stops_a_run_with_a_checkpoint_to_resume_from() {
    let dir = folder("sigint");
    let data = damper_data();
    let opts = Options::default().rtol(1e-6).atol(1e-8);
    let settings = Settings {
        method: Method::Forward { width: 8 },
        schedule: Schedule::Whole {
            iterations: 10,
            tolerance: 0.0,
        },
        ..Settings::default()
    };
    let sim = || Simulation::with_slots(Quadratic, (damper_net(),)).unwrap();
    let wrt = Wrt::param_range(sim().slot_weights("damper").unwrap());
    let path = dir.join("checkpoint.json");
    let interrupt = Interrupt::watch().unwrap();
    let mut first = sim();
    let stopped = Trainer::new(&mut first, &data, &wrt, &opts, Adam::new(0.02))
        .settings(settings.clone())
        .checkpoints(&path, 0, true)
        .interrupt(interrupt.clone())
        .observe(|it| {
            if it.iteration == 3 {
                let pid = std::process::id().to_string();
                let sent = std::process::Command::new("kill")
                    .args(["-INT", &pid])
                    .status();
                assert!(sent.unwrap().success());
                // Delivered before the run looks for it.
                while interrupt.check().is_ok() {
                    std::thread::yield_now();
                }
            }
            ControlFlow::Continue(())
        })
        .run()
        .unwrap();
    assert!(
        stopped.interrupted && stopped.iterations == 3,
        "{stopped:?}"
    );
    assert!(path.exists());
    // Resumed (without the signal), it ends where an uninterrupted run does.
    let mut second = sim();
    let resumed = Trainer::new(&mut second, &data, &wrt, &opts, Adam::new(0.02))
        .settings(settings.clone())
        .checkpoints(&path, 0, true)
        .run()
        .unwrap();
    let mut whole = sim();
    let reference = Trainer::new(&mut whole, &data, &wrt, &opts, Adam::new(0.02))
        .settings(settings)
        .run()
        .unwrap();
    assert_eq!((resumed.iterations, resumed.last), (10, reference.last));
    assert_eq!(second.parameters(), whole.parameters());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_interrupted_run_resumes_to_the_same_bits() {
    let dir = folder("resume");
    let data = damper_data();
    let opts = Options::default().rtol(1e-6).atol(1e-8);
    let settings = Settings {
        method: Method::Adjoint,
        schedule: Schedule::Growing {
            initial: 5,
            threshold: 1e-3,
            max_stage_iterations: 6,
        },
        l2: 1e-4,
        ..Settings::default()
    };
    let sim = || Simulation::with_slots(Quadratic, (damper_net(),)).unwrap();
    let wrt = Wrt::param_range(sim().slot_weights("damper").unwrap());
    let adam = || Adam::new(0.02).clip_norm(1.0);
    // Uninterrupted.
    let mut whole = sim();
    let reference = Trainer::new(&mut whole, &data, &wrt, &opts, adam())
        .settings(settings.clone())
        .run()
        .unwrap();
    // Stopped after 4 steps, then resumed from the checkpoint.
    let path = dir.join("checkpoint.json");
    let mut first = sim();
    let stopped = Trainer::new(&mut first, &data, &wrt, &opts, adam())
        .settings(settings.clone())
        .checkpoints(&path, 3, true)
        .observe(|it| {
            if it.iteration == 4 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .run()
        .unwrap();
    assert!(
        stopped.interrupted && stopped.iterations == 4,
        "{:?}",
        (
            stopped.interrupted,
            stopped.iterations,
            stopped.finished,
            stopped.last
        )
    );
    let mut second = sim();
    let resumed = Trainer::new(&mut second, &data, &wrt, &opts, adam())
        .settings(settings.clone())
        .checkpoints(&path, 3, true)
        .run()
        .unwrap();
    assert_eq!(resumed.iterations, reference.iterations);
    assert_eq!(resumed.last, reference.last);
    let bits = |s: &Simulation<Quadratic, (Prescaled<Mlp>,)>| {
        s.parameters()
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&second), bits(&whole));
    // A checkpoint of another run is refused...
    let other = Settings {
        l2: 0.0,
        ..settings.clone()
    };
    let err = Trainer::new(&mut sim(), &data, &wrt, &opts, adam())
        .settings(other)
        .checkpoints(&path, 3, true)
        .run()
        .unwrap_err();
    assert!(
        matches!(err, TrainError::Checkpoint { .. }) && err.to_string().contains("another run"),
        "{err}"
    );
    // ... as is one of another dataset ...
    let fewer = Dataset::new(data.experiments()[..2].to_vec()).unwrap();
    let err = Trainer::new(&mut sim(), &fewer, &wrt, &opts, adam())
        .settings(settings.clone())
        .checkpoints(&path, 3, true)
        .run()
        .unwrap_err();
    assert!(
        err.to_string().contains("its dataset (fingerprint)"),
        "{err}"
    );
    // ... and a truncated one.
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let err = Trainer::new(&mut sim(), &data, &wrt, &opts, adam())
        .settings(settings)
        .checkpoints(&path, 3, true)
        .run()
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("is not a complete training checkpoint"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Plain gradient descent with a fixed step: a user's own optimiser.
struct Descent {
    rate: f64,
    steps: usize,
}

impl modia_runtime::train::Optimizer for Descent {
    fn name(&self) -> &'static str {
        "descent"
    }
    fn check_settings(&self) -> Result<(), modia_runtime::train::OptimizerError> {
        Ok(())
    }
    fn step<E>(
        &mut self,
        x: &mut [f64],
        _value: f64,
        gradient: &[f64],
        _evaluate: &mut modia_runtime::train::Evaluate<'_, E>,
    ) -> Result<modia_runtime::train::StepOutcome, modia_runtime::train::StepError<E>> {
        for (x, g) in x.iter_mut().zip(gradient) {
            *x -= self.rate * g;
        }
        self.steps += 1;
        Ok(modia_runtime::train::StepOutcome::Moved)
    }
    fn state(&self) -> serde_json::Value {
        serde_json::json!(self.steps)
    }
    fn restore(
        &mut self,
        state: &serde_json::Value,
    ) -> Result<(), modia_runtime::train::OptimizerError> {
        self.steps = state.as_u64().unwrap_or(0) as usize;
        Ok(())
    }
}

#[test]
fn a_users_optimizer_fits_a_damper_from_its_measured_force() {
    // The damper force f is an algebraic variable: the loss observes it,
    // and the adjoint pulls its adjoint back through `observe` (f depends
    // on the trained cq directly).
    let physics = Simulation::new(Quadratic);
    let opts = Options::default().rtol(1e-10).atol(1e-12);
    let sol = physics
        .simulate(0.0, 3.0, &opts.clone().saveat_every(0.1))
        .unwrap();
    let data = Dataset::new(vec![Experiment::from_solution("f", &sol, &["f"]).unwrap()]).unwrap();
    let mut sim = Simulation::new(Quadratic);
    sim.set("cq", 0.4).unwrap();
    let settings = Settings {
        method: Method::Adjoint,
        schedule: Schedule::Whole {
            iterations: 2000,
            tolerance: 1e-9,
        },
        ..Settings::default()
    };
    let training = Trainer::new(
        &mut sim,
        &data,
        &Wrt::params(&["cq"]),
        &opts,
        Descent {
            rate: 0.5,
            steps: 0,
        },
    )
    .settings(settings)
    .run()
    .unwrap();
    assert!(training.finished, "{:?}", training.last);
    assert_eq!(training.record.optimizer, "descent");
    let cq = sim.parameters()[1];
    assert!((cq - 0.8).abs() < 1e-6, "cq = {cq}");
}
