//! The paper's training (spec §9.2): the grey-box network fitted to the
//! reference trajectory of p1 (x and y at 32 checkpoints over 10 s) by a
//! growing horizon, starting from the first three checkpoints, with Adam.
//!
//! What the paper leaves open (spec A9) is chosen here, in
//! [`TrainingSetup::default`]: the threshold `d_t` = 1.5 m, Adam with step
//! 0.01, at most 5000 steps per stage, the network seed 0, the paper's
//! solver settings (Tsit5, rtol 1e-3, atol 1e-6), and gradients by the
//! adjoint (the paper used an adjoint too, DiffEqSensitivity's default).

use crate::Maneuver;
use crate::components::ComponentVehicle;
use crate::experiment::options;
use crate::grey_box::{SLOT, checkpoints, paper_experiment, paper_network, simulation};
use modia_runtime::train::{Adam, Dataset, Iteration, Schedule, Settings, Trainer, Training};
use modia_runtime::{Method, Slot, Wrt};
use std::ops::ControlFlow;
use std::path::Path;

/// The choices of a training run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingSetup {
    /// Seed of the network's Glorot-uniform initial weights.
    pub seed: u64,
    /// Adam's step size.
    pub learning_rate: f64,
    /// `d_t` in metres.
    pub threshold: f64,
    /// Steps after which a stage above `d_t` ends the run unfinished.
    pub max_stage_iterations: usize,
    /// How many of the 32 checkpoints of `C_final` to fit (32: to 10 s).
    pub checkpoints: usize,
    /// Relative tolerance of the simulations.
    pub rtol: f64,
    /// Absolute tolerance of the simulations.
    pub atol: f64,
    /// Forward mode, the adjoint, or the cheaper of the two.
    pub method: Method,
}

impl Default for TrainingSetup {
    fn default() -> Self {
        TrainingSetup {
            seed: 0,
            learning_rate: 0.01,
            threshold: 1.5,
            max_stage_iterations: 5000,
            checkpoints: 32,
            rtol: 1e-3,
            atol: 1e-6,
            method: Method::Adjoint,
        }
    }
}

/// A finished (or stopped) run: the trained weights and the stages.
#[derive(Debug, Clone)]
pub struct TrainedNetwork {
    /// The 232 weights reached.
    pub theta: Vec<f64>,
    /// What the growing horizon did.
    pub training: Training,
}

/// Where a run keeps its training state: the checkpoint file, written
/// after every stage and every 100 steps, and whether to resume from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resumable<'a> {
    /// The checkpoint file.
    pub path: &'a Path,
    /// Continue from it if it exists (a checkpoint of other settings is an error).
    pub resume: bool,
}

/// Trains the paper's network on p1; `observe` sees every evaluation and
/// can stop the training there ([`ControlFlow::Break`]), which then
/// returns the weights reached, unfinished (and with `checkpoint`, their
/// whole training state in its file, to resume from).
pub fn train_paper_network(
    setup: &TrainingSetup,
    checkpoint: Option<Resumable<'_>>,
    observe: impl FnMut(&Iteration) -> ControlFlow<()>,
) -> Result<TrainedNetwork, Box<dyn std::error::Error>> {
    let maneuver = Maneuver::P1;
    let mut sim = simulation(
        ComponentVehicle,
        &maneuver,
        &paper_network(setup.seed).initial_weights(),
    )?;
    let weights = sim.slot_weights(SLOT)?;
    let opts = options(&maneuver, setup.rtol, setup.atol, 0.05);
    let last = checkpoints()[setup.checkpoints.clamp(1, 32) - 1];
    let data = Dataset::new(vec![paper_experiment("p1", &maneuver)?.window(0.0, last)])?;
    let settings = Settings {
        method: setup.method,
        schedule: Schedule::Growing {
            initial: 3,
            threshold: setup.threshold,
            max_stage_iterations: setup.max_stage_iterations,
        },
        seed: setup.seed,
        ..Settings::default()
    };
    let wrt = Wrt::param_range(weights.clone());
    let mut trainer = Trainer::new(&mut sim, &data, &wrt, &opts, Adam::new(setup.learning_rate))
        .settings(settings)
        .observe(observe);
    if let Some(c) = checkpoint {
        trainer = trainer.checkpoints(c.path, 100, c.resume);
    }
    let training = trainer.run()?;
    Ok(TrainedNetwork {
        theta: sim.parameters()[weights].to_vec(),
        training,
    })
}

/// Writes the network's weights `theta` to the file `path` in the library's
/// parameter format ([`modia_runtime::SavedParameters`], atomically): the
/// parameters of the grey-box simulation of p1, the training maneuver, so
/// that `load_parameters_json` loads them back into a grey-box simulation.
pub fn save_weights(theta: &[f64], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    simulation(ComponentVehicle, &Maneuver::P1, theta)?.save_parameters_file(path)?;
    Ok(())
}

/// How closely the grey-box model with trained weights follows the
/// reference model on one maneuver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validation {
    /// Grey-box `(x, y)` at 10 s.
    pub at_10: [f64; 2],
    /// Reference `(x, y)` at 10 s.
    pub reference_at_10: [f64; 2],
    /// Largest `|Δx|`, `|Δy|` on the 0.05 s grid up to 10 s (the training horizon).
    pub d_max_10: f64,
    /// The same up to 15 s (the paper's simulations).
    pub d_max_15: f64,
    /// Largest `|Δψ|` up to 15 s (ψ was not trained on).
    pub psi_max_15: f64,
}

/// Simulates `maneuver` over the spec's 15 s with the grey-box model
/// (weights `theta`, at `rtol`) and the reference model (rtol 1e-8), and
/// compares x and y on a 0.05 s grid.
pub fn validate(
    maneuver: &Maneuver,
    theta: &[f64],
    rtol: f64,
) -> Result<Validation, Box<dyn std::error::Error>> {
    let (t0, t1) = crate::experiment::SPAN;
    let grey = simulation(ComponentVehicle, maneuver, theta)?.simulate(
        t0,
        t1,
        &options(maneuver, rtol, rtol * 1e-3, 0.05),
    )?;
    let reference = crate::experiment::run(maneuver, 1e-8, 1e-10, 0.05)?;
    let deviation = |signals: &[&str], until: f64| {
        (0..grey.t().len())
            .filter(|&k| grey.t()[k] <= until + 1e-9)
            .flat_map(|k| signals.iter().map(move |&s| (k, s)))
            .map(|(k, s)| (grey[s][k] - reference[s][k]).abs())
            .fold(0.0, f64::max)
    };
    let at = |sol: &modia_runtime::Solution, s: &str| sol.at(s, 10.0).unwrap_or(f64::NAN);
    Ok(Validation {
        at_10: [at(&grey, "x"), at(&grey, "y")],
        reference_at_10: [at(&reference, "x"), at(&reference, "y")],
        d_max_10: deviation(&["x", "y"], 10.0),
        d_max_15: deviation(&["x", "y"], t1),
        psi_max_15: deviation(&["psi"], t1),
    })
}
