//! Runs the vehicle experiment: simulates the reference model on the
//! maneuvers p1..p4, trains the grey-box network on p1 by the paper's
//! growing horizon, and validates the trained model on p1..p4; writes the
//! trajectories as CSV, the trained weights as JSON, and the paper's
//! figures (Figs. 2-6) as SVG and PNG.
//!
//! Usage: `cargo run --release -p gbm-vehicle [-- --help]`.

use clap::Parser;
use gbm_vehicle::Maneuver;
use gbm_vehicle::experiment::{REFERENCE, SPAN, options, run, write_csv};
use gbm_vehicle::grey_box::simulation;
use gbm_vehicle::plots::{self, Figure, ManeuverFigure, NormalLoadFigure};
use gbm_vehicle::training::{TrainingSetup, train_paper_network, validate};
use modia_runtime::Solution;
use modia_runtime::train::Gradients;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The paper's vehicle experiment.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Directory for the CSV files and the trained weights.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Only simulate the reference model; do not train.
    #[arg(long)]
    no_train: bool,
    /// Seed of the network's initial weights.
    #[arg(long, default_value_t = TrainingSetup::default().seed)]
    seed: u64,
    /// Adam's step size.
    #[arg(long, default_value_t = TrainingSetup::default().learning_rate)]
    learning_rate: f64,
    /// The growing horizon's threshold d_t in metres.
    #[arg(long, default_value_t = TrainingSetup::default().threshold)]
    threshold: f64,
    /// Steps after which a stage above d_t stops the training.
    #[arg(long, default_value_t = TrainingSetup::default().max_stage_iterations)]
    max_stage_iterations: usize,
    /// How many of the 32 checkpoints (every 10/32 s) to fit.
    #[arg(long, default_value_t = TrainingSetup::default().checkpoints)]
    checkpoints: usize,
    /// Compute the gradients by forward mode instead of the adjoint.
    #[arg(long)]
    forward_mode: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    std::fs::create_dir_all(&args.out)?;
    let references = reference(&args.out)?;
    if !args.no_train {
        let setup = TrainingSetup {
            seed: args.seed,
            learning_rate: args.learning_rate,
            threshold: args.threshold,
            max_stage_iterations: args.max_stage_iterations,
            checkpoints: args.checkpoints,
            gradients: if args.forward_mode {
                Gradients::ForwardMode
            } else {
                Gradients::Adjoint
            },
            ..TrainingSetup::default()
        };
        let theta = train(&setup, &args.out)?;
        validation(&theta, &references, &args.out)?;
    }
    Ok(())
}

/// The reference model on p1..p4 against spec §11; returns the solutions.
fn reference(out: &Path) -> Result<Vec<Solution>, Box<dyn std::error::Error>> {
    let mut solutions = Vec::new();
    println!(
        "reference model, Tsit5 at rtol 1e-8, atol 1e-10, saved every 0.05 s; spec §11 in brackets\n"
    );
    println!(
        "{:<4} {:>22} {:>22} {:>22} {:>8} {:>10}",
        "", "x(10) [m]", "y(10) [m]", "psi(10) [rad]", "steps", "time"
    );
    for ((name, maneuver), (_, reference)) in Maneuver::ALL.iter().zip(REFERENCE) {
        let started = Instant::now();
        let sol = run(maneuver, 1e-8, 1e-10, 0.05)?;
        let elapsed = started.elapsed();
        let cell = |signal: &str, k: usize| {
            format!(
                "{:.4} [{}]",
                sol.at(signal, 10.0).unwrap_or(f64::NAN),
                reference.at_10[k]
            )
        };
        println!(
            "{name:<4} {:>22} {:>22} {:>22} {:>8} {:>8.2?}",
            cell("x", 0),
            cell("y", 1),
            cell("psi", 2),
            sol.stats().accepted_steps,
            elapsed
        );
        write_csv(&sol, &mut create(&out.join(format!("{name}.csv")))?)?;
        solutions.push(sol);
    }
    println!(
        "\ntrajectories written to {}/p1.csv .. p4.csv",
        out.display()
    );
    Ok(solutions)
}

/// Trains the network on p1; returns the weights, also written to
/// `theta-trained.json` (the layout of `data/gbm-theta-fitted.json`).
fn train(setup: &TrainingSetup, out: &Path) -> Result<Vec<f64>, Box<dyn std::error::Error>> {
    println!(
        "\ntraining the 9-10-10-2 network on p1 (x, y at {} checkpoints to {} s): growing horizon from 3 checkpoints, d_t = {} m, Adam {}, seed {}, Tsit5 rtol {} atol {}, gradients by {:?}\n",
        setup.checkpoints,
        10.0 / 32.0 * setup.checkpoints as f64,
        setup.threshold,
        setup.learning_rate,
        setup.seed,
        setup.rtol,
        setup.atol,
        setup.gradients
    );
    let started = Instant::now();
    let mut horizon = 0;
    let trained = train_paper_network(setup, |it| {
        if it.checkpoints != horizon || it.iteration % 500 == 0 && it.iteration > 0 {
            horizon = it.checkpoints;
            println!(
                "  step {:>6}  horizon {:>2} checkpoints (to {:>6.3} s)  loss {:>10.4e} m²  d_max {:>8.4} m  {:>7.1?}",
                it.iteration,
                it.checkpoints,
                10.0 / 32.0 * it.checkpoints as f64,
                it.loss,
                it.d_max,
                started.elapsed()
            );
        }
    })?;
    let t = &trained.training;
    println!(
        "\n{} after {} steps in {:.1?}: {} of 32 checkpoints fitted, last loss {:.4e} m², d_max {:.4} m",
        if t.finished {
            "finished"
        } else {
            "stopped (a stage reached its step limit)"
        },
        t.iterations,
        started.elapsed(),
        t.stages.last().map_or(0, |s| s.checkpoints),
        t.last.loss,
        t.last.d_max
    );
    let path = out.join("theta-trained.json");
    serde_json::to_writer(
        create(&path)?,
        &serde_json::json!({ "theta": trained.theta }),
    )?;
    println!("weights written to {}", path.display());
    Ok(trained.theta)
}

/// The trained grey-box model against the reference solutions on p1..p4,
/// and the paper's figures of both.
fn validation(
    theta: &[f64],
    references: &[Solution],
    out: &Path,
) -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "\ntrained grey-box model (Tsit5 rtol 1e-6) against the reference model; largest deviations on the 0.05 s grid\n"
    );
    println!(
        "{:<4} {:>22} {:>22} {:>14} {:>14} {:>16}",
        "", "x(10) [m] (ref)", "y(10) [m] (ref)", "d_max 0-10 s", "d_max 0-15 s", "max |Δψ| 0-15 s"
    );
    let mut grey_boxes = Vec::new();
    for ((name, maneuver), reference) in Maneuver::ALL.iter().zip(references) {
        let v = validate(maneuver, theta, 1e-6)?;
        println!(
            "{name:<4} {:>22} {:>22} {:>12.3} m {:>12.3} m {:>12.4} rad",
            format!("{:.3} ({:.3})", v.at_10[0], v.reference_at_10[0]),
            format!("{:.3} ({:.3})", v.at_10[1], v.reference_at_10[1]),
            v.d_max_10,
            v.d_max_15,
            v.psi_max_15
        );
        let sol = simulation(maneuver, theta)?.simulate(
            SPAN.0,
            SPAN.1,
            &options(maneuver, 1e-6, 1e-9, 0.05),
        )?;
        write_csv(&sol, &mut create(&out.join(format!("gbm-{name}.csv")))?)?;
        let figure = ManeuverFigure {
            title: format!("{name}: reference (blue) and grey box (red), crosses at 10 s"),
            reference,
            grey_box: &sol,
            mark: 10.0,
        };
        save_figure(&figure, out, &format!("track-{name}"))?;
        grey_boxes.push(sol);
    }
    let loads = NormalLoadFigure {
        title: "p2: normal loads of the grey box, physical and network".into(),
        grey_box: &grey_boxes[1],
    };
    save_figure(&loads, out, "normal-loads-p2")?;
    println!(
        "\ngrey-box trajectories written to {0}/gbm-p1.csv .. gbm-p4.csv; figures (svg, png) to {0}/track-p1 .. track-p4 (paper Figs. 2-5) and {0}/normal-loads-p2 (Fig. 6)",
        out.display()
    );
    Ok(())
}

/// Writes `figure` as `<out>/<stem>.svg` and `.png`.
fn save_figure(
    figure: &impl Figure,
    out: &Path,
    stem: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    for ext in ["svg", "png"] {
        plots::save(figure, &out.join(format!("{stem}.{ext}")))
            .map_err(|e| -> Box<dyn std::error::Error> { e })?;
    }
    Ok(())
}

fn create(path: &Path) -> std::io::Result<std::io::BufWriter<std::fs::File>> {
    Ok(std::io::BufWriter::new(std::fs::File::create(path)?))
}
