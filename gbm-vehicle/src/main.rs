//! Runs the vehicle experiment: simulates the reference model on the
//! maneuvers p1..p4, trains the grey-box network on p1 by the paper's
//! growing horizon, and validates the trained model on p1..p4; writes the
//! trajectories as CSV, the trained weights as JSON, and the paper's
//! figures (Figs. 2-6) as SVG and PNG.
//!
//! Usage: `cargo run --release -p gbm-vehicle [-- --help]`.
//!
//! Every file is written atomically (no partial file under a final name);
//! SIGINT and SIGTERM stop the run at its next step, saving the weights a
//! training reached. Exit codes: 0 done, 1 failed (the message says why,
//! naming the file for I/O), 2 bad arguments, 128 + the signal when
//! interrupted, 141 when standard output was closed.

use clap::Parser;
use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::experiment::{REFERENCE, SPAN, options, run as simulate};
use gbm_vehicle::grey_box::{checkpoints, simulation};
use gbm_vehicle::plots::{Lines, ManeuverFigure, NormalLoadFigure};
use gbm_vehicle::study::{
    MANEUVERS as STUDY_MANEUVERS, StudySetup, VARIANTS, VariantResult, markdown, run_variant,
};
use gbm_vehicle::training::{
    Resumable, TrainingSetup, save_weights, train_paper_network, validate,
};
use modia_runtime::Method;
use modia_runtime::Solution;
use modia_runtime::files::{FileError, check_writable, write_atomic};
use modia_runtime::plot::{self, Figure};
use modia_runtime::train::{Interrupt, Interrupted};
use std::error::Error;
use std::io::{self, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The paper's vehicle experiment.
#[derive(Parser, Debug)]
#[command(version, about, allow_negative_numbers = true)]
struct Args {
    /// Directory for the CSV files, the trained weights and the figures.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Only simulate the reference model; do not train.
    #[arg(long)]
    no_train: bool,
    /// Seed of the network's initial weights.
    #[arg(long, default_value_t = TrainingSetup::default().seed)]
    seed: u64,
    /// Adam's step size (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().learning_rate, value_parser = positive)]
    learning_rate: f64,
    /// The growing horizon's threshold d_t in metres (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().threshold, value_parser = positive)]
    threshold: f64,
    /// Steps after which a stage above d_t stops the training (at least 1).
    #[arg(long, default_value_t = TrainingSetup::default().max_stage_iterations, value_parser = stage_limit)]
    max_stage_iterations: usize,
    /// How many of the 32 checkpoints (every 10/32 s) to fit (1 to 32).
    #[arg(long, default_value_t = TrainingSetup::default().checkpoints, value_parser = checkpoint_count)]
    checkpoints: usize,
    /// Compute the gradients by forward mode instead of the adjoint.
    #[arg(long)]
    forward_mode: bool,
    /// Run the study beyond the paper instead of the paper's training: the
    /// variants (a)..(f) of the grey box, each trained and validated, with
    /// `<out>/study/report.md` and `report.json`.
    #[arg(long)]
    study: bool,
    /// Continue an interrupted training from `<out>/training-checkpoint.json`
    /// (with the same settings) instead of starting afresh.
    #[arg(long)]
    resume: bool,
}

/// A finite number greater than 0 (d_t, Adam's step size).
fn positive(text: &str) -> Result<f64, String> {
    let allowed = "it must be a finite number greater than 0";
    match text.parse::<f64>() {
        Ok(value) if value.is_finite() && value > 0.0 => Ok(value),
        Ok(_) => Err(allowed.into()),
        Err(_) => Err(format!("it is not a number ({allowed})")),
    }
}

/// A number of checkpoints: 1 to as many as the training data has.
fn checkpoint_count(text: &str) -> Result<usize, String> {
    let all = checkpoints().len();
    whole_number(text, 1..=all, &format!("from 1 to {all}"))
}

/// A stage's step limit: at least 1.
fn stage_limit(text: &str) -> Result<usize, String> {
    whole_number(text, 1..=usize::MAX, "of at least 1")
}

/// A whole number in `range`, or the message that it must be one `allowed`.
fn whole_number(
    text: &str,
    range: std::ops::RangeInclusive<usize>,
    allowed: &str,
) -> Result<usize, String> {
    text.parse()
        .ok()
        .filter(|n| range.contains(n))
        .ok_or_else(|| format!("it must be a whole number {allowed}"))
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&*e),
    }
}

/// Reports why the run ended early, and its exit code: 128 + the signal
/// for an interrupt, 141 (as a process ended by SIGPIPE) without a word
/// when standard output was closed (`gbm-vehicle | head -1`), else 1.
fn fail(e: &(dyn Error + 'static)) -> ExitCode {
    if e.downcast_ref::<io::Error>()
        .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    {
        return ExitCode::from(141);
    }
    let (code, hint) = match e.downcast_ref::<Interrupted>() {
        Some(interrupted) => (
            interrupted.exit_code(),
            "; every file written so far is complete; run the same command again to redo the run (add --resume to continue an interrupted training)",
        ),
        None => (1, ""),
    };
    // If standard error is closed too, there is nowhere left to report to.
    let _ = writeln!(io::stderr(), "gbm-vehicle: {e}{hint}");
    ExitCode::from(code)
}

/// The whole experiment: the out folder, the reference, and unless
/// `--no-train` the training and the validation.
fn run(args: &Args) -> Result<(), Box<dyn Error>> {
    let interrupt =
        Interrupt::watch().map_err(|e| format!("cannot watch for SIGINT and SIGTERM: {e}"))?;
    std::fs::create_dir_all(&args.out).map_err(|source| FileError {
        path: args.out.clone(),
        source,
    })?;
    check_writable(&args.out)?;
    let mut out = Console(io::stdout().lock());
    let references = reference(&args.out, &interrupt, &mut out)?;
    if args.study {
        let setup = StudySetup {
            seed: args.seed,
            learning_rate: args.learning_rate,
            threshold: args.threshold,
            max_stage_iterations: args
                .max_stage_iterations
                .min(StudySetup::default().max_stage_iterations),
            ..StudySetup::default()
        };
        return study(
            &setup,
            &references,
            &args.out.join("study"),
            &interrupt,
            &mut out,
        );
    }
    if !args.no_train {
        let setup = TrainingSetup {
            seed: args.seed,
            learning_rate: args.learning_rate,
            threshold: args.threshold,
            max_stage_iterations: args.max_stage_iterations,
            checkpoints: args.checkpoints,
            method: if args.forward_mode {
                Method::Forward { width: 16 }
            } else {
                Method::Adjoint
            },
            ..TrainingSetup::default()
        };
        let theta = train(&setup, &args.out, args.resume, &interrupt, &mut out)?;
        validation(&theta, &references, &args.out, &interrupt, &mut out)?;
    }
    Ok(())
}

/// Standard output, whose errors say so; a closed pipe stays a
/// [`io::ErrorKind::BrokenPipe`], which ends the run quietly.
struct Console<W>(W);

impl<W: Write> Write for Console<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.write(buf).map_err(Self::named)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.0.flush().map_err(Self::named)
    }
}

impl<W> Console<W> {
    /// `e`, saying that it is standard output that failed.
    fn named(e: io::Error) -> io::Error {
        match e.kind() {
            io::ErrorKind::BrokenPipe => e,
            kind => io::Error::new(kind, format!("cannot write to standard output: {e}")),
        }
    }
}

/// The reference model on p1..p4 against spec §11, each written to
/// `<out>/<name>.csv`; returns the solutions.
fn reference(
    out: &Path,
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<Vec<Solution>, Box<dyn Error>> {
    let mut solutions = Vec::new();
    writeln!(
        console,
        "reference model, Tsit5 at rtol 1e-8, atol 1e-10, saved every 0.05 s; spec §11 in brackets\n"
    )?;
    writeln!(
        console,
        "{:<4} {:>22} {:>22} {:>22} {:>8} {:>10}",
        "", "x(10) [m]", "y(10) [m]", "psi(10) [rad]", "steps", "time"
    )?;
    for ((name, maneuver), (_, reference)) in Maneuver::ALL.iter().zip(REFERENCE) {
        interrupt.check()?;
        let started = Instant::now();
        let sol = simulate(maneuver, 1e-8, 1e-10, 0.05)?;
        let elapsed = started.elapsed();
        let cell = |signal: &str, k: usize| {
            format!(
                "{:.4} [{}]",
                sol.at(signal, 10.0).unwrap_or(f64::NAN),
                reference.at_10[k]
            )
        };
        sol.write_csv(&out.join(format!("{name}.csv")))?;
        writeln!(
            console,
            "{name:<4} {:>22} {:>22} {:>22} {:>8} {:>8.2?}",
            cell("x", 0),
            cell("y", 1),
            cell("psi", 2),
            sol.stats().accepted_steps,
            elapsed
        )?;
        solutions.push(sol);
    }
    writeln!(
        console,
        "\ntrajectories written to {}/p1.csv .. p4.csv",
        out.display()
    )?;
    Ok(solutions)
}

/// Trains the network on p1; returns the weights, also written to
/// `<out>/theta-trained.json` in the library's parameter format. A signal
/// stops the training at its next step; the weights reached are then
/// written to `<out>/theta-checkpoint.json` and the run ends
/// [`Interrupted`].
fn train(
    setup: &TrainingSetup,
    out: &Path,
    resume: bool,
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<Vec<f64>, Box<dyn Error>> {
    writeln!(
        console,
        "\ntraining the 9-10-10-2 network on p1 (x, y at {} checkpoints to {} s): growing horizon from 3 checkpoints, d_t = {} m, Adam {}, seed {}, Tsit5 rtol {} atol {}, gradients by {:?}\n",
        setup.checkpoints,
        10.0 / 32.0 * setup.checkpoints as f64,
        setup.threshold,
        setup.learning_rate,
        setup.seed,
        setup.rtol,
        setup.atol,
        setup.method
    )?;
    let started = Instant::now();
    let mut horizon = 0;
    let mut failed = None;
    let state = out.join("training-checkpoint.json");
    let checkpoint = Resumable {
        path: &state,
        resume,
    };
    let trained = train_paper_network(setup, Some(checkpoint), |it| {
        if it.horizon.unwrap_or(32) != horizon || it.iteration % 500 == 0 && it.iteration > 0 {
            horizon = it.horizon.unwrap_or(32);
            let printed = writeln!(
                console,
                "  step {:>6}  horizon {:>2} checkpoints (to {:>6.3} s)  loss {:>10.4e} m²  d_max {:>8.4} m  {:>7.1?}",
                it.iteration,
                it.horizon.unwrap_or(32),
                10.0 / 32.0 * it.horizon.unwrap_or(32) as f64,
                it.loss,
                it.d_max,
                started.elapsed()
            );
            if let Err(e) = printed {
                failed = Some(e);
                return ControlFlow::Break(());
            }
        }
        match interrupt.check() {
            Ok(()) => ControlFlow::Continue(()),
            Err(_) => ControlFlow::Break(()),
        }
    })?;
    if let Some(e) = failed {
        return Err(e.into());
    }
    let t = &trained.training;
    if let Err(interrupted) = interrupt.check() {
        let path = out.join("theta-checkpoint.json");
        save_weights(&trained.theta, &path)?;
        writeln!(
            console,
            "\ntraining interrupted after {} steps ({} checkpoints in the horizon, loss {:.4e} m², d_max {:.4} m); the weights reached are in {}, the training state in {}: run the same command with --resume to continue",
            t.iterations,
            t.last.horizon.unwrap_or(32),
            t.last.loss,
            t.last.d_max,
            path.display(),
            state.display()
        )?;
        return Err(interrupted.into());
    }
    writeln!(
        console,
        "\n{} after {} steps in {:.1?}: {} of 32 checkpoints fitted, last loss {:.4e} m², d_max {:.4} m",
        if t.finished {
            "finished"
        } else {
            "stopped (a stage reached its step limit)"
        },
        t.iterations,
        started.elapsed(),
        t.stages.last().map_or(0, |s| s.horizon.unwrap_or(32)),
        t.last.loss,
        t.last.d_max
    )?;
    let path = out.join("theta-trained.json");
    save_weights(&trained.theta, &path)?;
    writeln!(console, "weights written to {}", path.display())?;
    Ok(trained.theta)
}

/// The trained grey-box model against the reference solutions on p1..p4,
/// and the paper's figures of both.
fn validation(
    theta: &[f64],
    references: &[Solution],
    out: &Path,
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    writeln!(
        console,
        "\ntrained grey-box model (Tsit5 rtol 1e-6) against the reference model; largest deviations on the 0.05 s grid\n"
    )?;
    writeln!(
        console,
        "{:<4} {:>22} {:>22} {:>14} {:>14} {:>16}",
        "", "x(10) [m] (ref)", "y(10) [m] (ref)", "d_max 0-10 s", "d_max 0-15 s", "max |Δψ| 0-15 s"
    )?;
    let mut grey_boxes = Vec::new();
    for ((name, maneuver), reference) in Maneuver::ALL.iter().zip(references) {
        interrupt.check()?;
        let v = validate(maneuver, theta, 1e-6)?;
        writeln!(
            console,
            "{name:<4} {:>22} {:>22} {:>12.3} m {:>12.3} m {:>12.4} rad",
            format!("{:.3} ({:.3})", v.at_10[0], v.reference_at_10[0]),
            format!("{:.3} ({:.3})", v.at_10[1], v.reference_at_10[1]),
            v.d_max_10,
            v.d_max_15,
            v.psi_max_15
        )?;
        let sol = simulation(ComponentVehicle, maneuver, theta)?.simulate(
            SPAN.0,
            SPAN.1,
            &options(maneuver, 1e-6, 1e-9, 0.05),
        )?;
        sol.write_csv(&out.join(format!("gbm-{name}.csv")))?;
        let figure = ManeuverFigure {
            title: format!("{name}: reference (blue) and grey box (red), crosses at 10 s"),
            reference,
            grey_box: &sol,
            mark: 10.0,
        };
        save_figure(&figure, out, &format!("track-{name}"), interrupt)?;
        grey_boxes.push(sol);
    }
    let loads = NormalLoadFigure {
        title: "p2: normal loads of the grey box, physical and network".into(),
        grey_box: &grey_boxes[1],
    };
    save_figure(&loads, out, "normal-loads-p2", interrupt)?;
    writeln!(
        console,
        "\ngrey-box trajectories written to {0}/gbm-p1.csv .. gbm-p4.csv; figures (svg, png) to {0}/track-p1 .. track-p4 (paper Figs. 2-5) and {0}/normal-loads-p2 (Fig. 6)",
        out.display()
    )?;
    Ok(())
}

/// The study: every variant trained and validated; its tracks and (for
/// the variants with both loads from the network) the loads along p2 as
/// figures, and the report in Markdown and JSON, in `out`.
fn study(
    setup: &StudySetup,
    references: &[Solution],
    out: &Path,
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    std::fs::create_dir_all(out).map_err(|source| FileError {
        path: out.to_owned(),
        source,
    })?;
    let mut results = Vec::new();
    for variant in &VARIANTS {
        writeln!(
            console,
            "
variant ({}) {}",
            variant.name, variant.title
        )?;
        let (result, solutions) = run_variant(variant, setup, references, interrupt)?;
        writeln!(
            console,
            "  {} steps in {:.1} s ({}); d_max 0-10 s on p1..p4: {}",
            result.record.iterations,
            result.seconds,
            if result.record.finished {
                "finished"
            } else {
                "not finished"
            },
            (result.maneuvers.iter())
                .map(|m| format!("{:.2} m", m.d_max_10))
                .collect::<Vec<_>>()
                .join(", ")
        )?;
        for (((name, _), reference), sol) in Maneuver::ALL.iter().zip(references).zip(&solutions) {
            let figure = ManeuverFigure {
                title: format!(
                    "({}) {name}: reference (blue) and grey box (red)",
                    variant.name
                ),
                reference,
                grey_box: sol,
                mark: 10.0,
            };
            save_figure(
                &figure,
                out,
                &format!("track-{}-{name}", variant.name),
                interrupt,
            )?;
        }
        let loads = NormalLoadFigure {
            title: format!("({}) p2: normal loads, physical and grey box", variant.name),
            grey_box: &solutions[1],
        };
        save_figure(
            &loads,
            out,
            &format!("normal-loads-{}-p2", variant.name),
            interrupt,
        )?;
        results.push(result);
    }
    study_figures(&results, out, interrupt)?;
    let md = markdown(&results, setup);
    write_atomic(&out.join("report.md"), |w| w.write_all(md.as_bytes()))?;
    write_atomic(&out.join("report.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &results).map_err(io::Error::other)
    })?;
    writeln!(
        console,
        "
{md}"
    )?;
    writeln!(
        console,
        "report written to {0}/report.md and {0}/report.json",
        out.display()
    )?;
    Ok(())
}

/// The study's summary figures: the steering input of every maneuver, the
/// d_max of every variant on p1..p4, and the training histories.
fn study_figures(
    results: &[VariantResult],
    out: &Path,
    interrupt: &Interrupt,
) -> Result<(), Box<dyn Error>> {
    let grid: Vec<f64> = (0..=300).map(|k| 0.05 * k as f64).collect();
    let steering = Lines {
        title: "steering input of p1..p6".into(),
        x_label: "t [s]".into(),
        y_label: "delta [rad]".into(),
        curves: (STUDY_MANEUVERS.iter())
            .map(|(name, m)| {
                (
                    name.to_string(),
                    grid.iter().map(|&t| (t, m.delta(t))).collect(),
                )
            })
            .collect(),
    };
    save_figure(&steering, out, "steering", interrupt)?;
    let summary = Lines {
        title: "d_max 0-10 s per variant (a..f = 1..6)".into(),
        x_label: "variant".into(),
        y_label: "d_max [m]".into(),
        curves: ["p1", "p2", "p3", "p4"]
            .iter()
            .enumerate()
            .map(|(j, name)| {
                let points = (results.iter().enumerate())
                    .map(|(i, r)| ((i + 1) as f64, r.maneuvers[j].d_max_10))
                    .collect();
                (name.to_string(), points)
            })
            .collect(),
    };
    save_figure(&summary, out, "summary", interrupt)?;
    for (what, field) in [("loss", 0), ("d_max", 1)] {
        let history = Lines {
            title: format!("{what} at the end of each stage"),
            x_label: "stage".into(),
            y_label: what.into(),
            curves: (results.iter())
                .map(|r| {
                    let points = (r.record.stages.iter().enumerate())
                        .map(|(k, s)| ((k + 1) as f64, if field == 0 { s.loss } else { s.d_max }))
                        .collect();
                    (format!("({})", r.name), points)
                })
                .collect(),
        };
        save_figure(&history, out, &format!("history-{what}"), interrupt)?;
    }
    Ok(())
}

/// Writes `figure` as `<out>/<stem>.svg` and `.png`, unless interrupted.
fn save_figure(
    figure: &impl Figure,
    out: &Path,
    stem: &str,
    interrupt: &Interrupt,
) -> Result<(), Box<dyn Error>> {
    for ext in ["svg", "png"] {
        interrupt.check()?;
        plot::save(figure, &out.join(format!("{stem}.{ext}")))
            .map_err(|e| -> Box<dyn Error> { e })?;
    }
    Ok(())
}
