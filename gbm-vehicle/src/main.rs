//! Runs the vehicle experiment: simulates the reference model on the
//! maneuvers p1..p4, trains the grey-box network on p1 by the paper's
//! growing horizon and validates it on p1..p4 (the command `paper`), then
//! trains and validates the study's six variants (`train --variant`), and
//! writes their figures (`plot`) and report (`report`); without a command
//! all of it. Writes the trajectories as CSV, the trained parameters as
//! JSON, the paper's figures (Figs. 2-6) and the study's as SVG and PNG.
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
    MANEUVERS as STUDY_MANEUVERS, StudySetup, Trained, TrainingSummary, VARIANTS, Variant,
    VariantResult, markdown, seed_summary, seeds_markdown, train_variant, validate_variant,
};
use gbm_vehicle::training::{
    Resumable, TrainingSetup, save_weights, train_paper_network, validate,
};
use modia_runtime::Method;
use modia_runtime::files::{FileError, check_writable, write_atomic};
use modia_runtime::plot::{self, Figure};
use modia_runtime::train::{Interrupt, Interrupted};
use modia_runtime::{SavedParameters, Solution};
use std::error::Error;
use std::io::{self, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// The paper's vehicle experiment and the study beyond it. Without a
/// command: the reference model, the paper's training and validation, then
/// every variant of the study trained, validated, plotted and reported.
#[derive(Parser, Debug)]
#[command(version, about, allow_negative_numbers = true)]
struct Args {
    /// What to run (all of it if none is given).
    #[command(subcommand)]
    command: Option<Command>,
    /// Directory for the CSV files, the trained weights, the figures and the report.
    #[arg(long, default_value = "out", global = true)]
    out: PathBuf,
    /// Seed of the networks' initial weights.
    #[arg(long, default_value_t = TrainingSetup::default().seed, global = true)]
    seed: u64,
    /// Train every variant once more for each seed of this range (`0-4`)
    /// and report the median and range of each figure (`<out>/study/seeds.md`).
    #[arg(long, value_parser = seed_range, global = true)]
    seeds: Option<(u64, u64)>,
    /// Adam's step size (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().learning_rate, value_parser = positive, global = true)]
    learning_rate: f64,
    /// The growing horizon's threshold d_t in metres (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().threshold, value_parser = positive, global = true)]
    threshold: f64,
    /// Steps after which a stage above d_t stops a training (at least 1).
    #[arg(long, default_value_t = TrainingSetup::default().max_stage_iterations, value_parser = stage_limit, global = true)]
    max_stage_iterations: usize,
    /// How many of the 32 checkpoints (every 10/32 s) the paper's training fits (1 to 32).
    #[arg(long, default_value_t = TrainingSetup::default().checkpoints, value_parser = checkpoint_count, global = true)]
    checkpoints: usize,
    /// Relative tolerance of the training simulations (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().rtol, value_parser = positive, global = true)]
    rtol: f64,
    /// Absolute tolerance of the training simulations (a finite number > 0).
    #[arg(long, default_value_t = TrainingSetup::default().atol, value_parser = positive, global = true)]
    atol: f64,
    /// Compute the paper's gradients by forward mode instead of the adjoint.
    #[arg(long, global = true)]
    forward_mode: bool,
    /// Continue interrupted trainings from their checkpoint files
    /// (`<out>/training-checkpoint.json`, `<out>/study/checkpoint-<variant>.json`)
    /// instead of starting afresh; the settings must be the same.
    #[arg(long, global = true)]
    resume: bool,
}

/// The parts of the run.
#[derive(clap::Subcommand, Debug)]
enum Command {
    /// The reference model on p1..p4 against spec §11, with CSV files.
    #[command(allow_negative_numbers = true)]
    Simulate,
    /// The paper's experiment: the reference, the network trained on p1 by
    /// the growing horizon, its validation on p1..p4 and Figs. 2-6.
    #[command(allow_negative_numbers = true)]
    Paper,
    /// Trains one variant of the study; saves its parameters to
    /// `<out>/study/weights-<variant>.json` and its record to
    /// `training-<variant>.json`, and validates it.
    #[command(allow_negative_numbers = true)]
    Train {
        /// The variant: a, b, c, d, e or f.
        #[arg(long, value_parser = variant_name)]
        variant: &'static str,
    },
    /// Validates saved parameters on p1..p4 against the reference.
    #[command(allow_negative_numbers = true)]
    Validate {
        /// A parameter file written by `train` (or the paper's `theta-trained.json`).
        #[arg(long)]
        params: PathBuf,
        /// Its variant (a..f); by default read off a file named `weights-<variant>.json`.
        #[arg(long, value_parser = variant_name)]
        variant: Option<&'static str>,
    },
    /// The study's figures from the saved parameters of every variant.
    #[command(allow_negative_numbers = true)]
    Plot,
    /// The study's report (`report.md`, `report.json`) from the saved
    /// parameters and records of every variant.
    #[command(allow_negative_numbers = true)]
    Report,
}

/// A variant of the study by name.
fn variant_name(text: &str) -> Result<&'static str, String> {
    VARIANTS
        .iter()
        .find(|v| v.name == text)
        .map(|v| v.name)
        .ok_or_else(|| {
            let names: Vec<&str> = VARIANTS.iter().map(|v| v.name).collect();
            format!(
                "there is no variant `{text}`; the variants are {}",
                names.join(", ")
            )
        })
}

/// A range of seeds, `a-b` with `a <= b` (or one seed).
fn seed_range(text: &str) -> Result<(u64, u64), String> {
    let allowed =
        "it must be a range of seeds such as 0-4 (whole numbers, the first not above the last)";
    let (a, b) = text.split_once('-').unwrap_or((text, text));
    match (a.trim().parse::<u64>(), b.trim().parse::<u64>()) {
        (Ok(a), Ok(b)) if a <= b => Ok((a, b)),
        _ => Err(allowed.into()),
    }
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

/// The run: the out folder checked first, then the command's parts.
fn run(args: &Args) -> Result<(), Box<dyn Error>> {
    let interrupt =
        Interrupt::watch().map_err(|e| format!("cannot watch for SIGINT and SIGTERM: {e}"))?;
    let study_dir = args.out.join("study");
    let folder = match args.command {
        None | Some(Command::Train { .. } | Command::Plot | Command::Report) => &study_dir,
        _ => &args.out,
    };
    std::fs::create_dir_all(folder).map_err(|source| FileError {
        path: folder.clone(),
        source,
    })?;
    check_writable(folder)?;
    let mut out = Console(io::stdout().lock());
    let references = reference(&args.out, &interrupt, &mut out)?;
    let setup = study_setup(args, args.seed);
    match &args.command {
        Some(Command::Simulate) => Ok(()),
        Some(Command::Paper) => paper(args, &references, &interrupt, &mut out),
        Some(Command::Train { variant }) => {
            let variant = variant_of(variant);
            let (result, _) = train_variant_into(
                variant,
                &setup,
                &study_dir,
                args.resume,
                &references,
                &interrupt,
                &mut out,
            )?;
            writeln!(out, "\n{}", markdown(&[result], &setup))?;
            Ok(())
        }
        Some(Command::Validate { params, variant }) => {
            validate_file(params, *variant, &references, &mut out)
        }
        Some(Command::Plot) => {
            let (results, solutions) =
                saved_variants(&study_dir, &references, &interrupt, &mut out)?;
            study_figures(&results, &solutions, &references, &study_dir, &interrupt)
        }
        Some(Command::Report) => {
            let (results, _) = saved_variants(&study_dir, &references, &interrupt, &mut out)?;
            report(&results, &setup, &study_dir, &mut out)
        }
        None => {
            paper(args, &references, &interrupt, &mut out)?;
            let (results, solutions) = train_all(
                &setup,
                &study_dir,
                args.resume,
                &references,
                &interrupt,
                &mut out,
            )?;
            study_figures(&results, &solutions, &references, &study_dir, &interrupt)?;
            report(&results, &setup, &study_dir, &mut out)?;
            if let Some((first, last)) = args.seeds {
                seeds(
                    args,
                    (first, last),
                    results,
                    &references,
                    &study_dir,
                    &interrupt,
                    &mut out,
                )?;
            }
            Ok(())
        }
    }
}

/// The paper's experiment: the training on p1 (unless interrupted) and its
/// validation with the paper's figures.
fn paper(
    args: &Args,
    references: &[Solution],
    interrupt: &Interrupt,
    out: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    let setup = TrainingSetup {
        seed: args.seed,
        learning_rate: args.learning_rate,
        threshold: args.threshold,
        max_stage_iterations: args.max_stage_iterations,
        checkpoints: args.checkpoints,
        rtol: args.rtol,
        atol: args.atol,
        method: if args.forward_mode {
            Method::Forward { width: 16 }
        } else {
            Method::Adjoint
        },
    };
    let theta = train(&setup, &args.out, args.resume, interrupt, out)?;
    validation(&theta, references, &args.out, interrupt, out)
}

/// The study's training choices from the command line, with `seed`.
fn study_setup(args: &Args, seed: u64) -> StudySetup {
    StudySetup {
        seed,
        learning_rate: args.learning_rate,
        threshold: args.threshold,
        max_stage_iterations: args
            .max_stage_iterations
            .min(StudySetup::default().max_stage_iterations),
        rtol: args.rtol,
        atol: args.atol,
        ..StudySetup::default()
    }
}

/// The variant called `name` (a name `variant_name` accepted).
fn variant_of(name: &str) -> &'static Variant {
    VARIANTS
        .iter()
        .find(|v| v.name == name)
        .expect("the command line checked the name")
}

/// Trains `variant` into `dir` (its parameters, its record, and while it
/// runs its checkpoint) and validates it; prints what it did.
fn train_variant_into(
    variant: &Variant,
    setup: &StudySetup,
    dir: &Path,
    resume: bool,
    references: &[Solution],
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(VariantResult, Vec<Solution>), Box<dyn Error>> {
    writeln!(
        console,
        "\nvariant ({}) {}, seed {}",
        variant.name, variant.title, setup.seed
    )?;
    let checkpoint = dir.join(format!("checkpoint-{}.json", variant.name));
    let trained = train_variant(
        variant,
        setup,
        Some(Resumable {
            path: &checkpoint,
            resume,
        }),
        interrupt,
    )?;
    let weights = dir.join(format!("weights-{}.json", variant.name));
    let json = serde_json::to_string_pretty(&trained.parameters)?;
    write_atomic(&weights, |w| w.write_all(json.as_bytes()))?;
    let summary = TrainingSummary {
        seconds: trained.seconds,
        record: trained.record.clone(),
    };
    let json = serde_json::to_string_pretty(&summary)?;
    write_atomic(&dir.join(format!("training-{}.json", variant.name)), |w| {
        w.write_all(json.as_bytes())
    })?;
    let (maneuvers, solutions) = validate_variant(variant, &trained.parameters, references)?;
    let result = trained.result(variant, maneuvers);
    writeln!(
        console,
        "  {} steps in {:.1} s ({}); d_max 0-10 s on p1..p4: {}; parameters in {}",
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
            .join(", "),
        weights.display()
    )?;
    Ok((result, solutions))
}

/// Every variant trained into `dir` and validated ([`train_variant_into`]).
fn train_all(
    setup: &StudySetup,
    dir: &Path,
    resume: bool,
    references: &[Solution],
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(Vec<VariantResult>, Vec<Validated>), Box<dyn Error>> {
    let mut results = Vec::new();
    let mut solutions = Vec::new();
    for variant in &VARIANTS {
        let (result, sols) =
            train_variant_into(variant, setup, dir, resume, references, interrupt, console)?;
        results.push(result);
        solutions.push(sols);
    }
    Ok((results, solutions))
}

/// Reads the JSON file `path` into a `T`, naming the file in any error.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, Box<dyn Error>> {
    let text = std::fs::read_to_string(path).map_err(|source| FileError {
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()).into())
}

/// Validates the parameter file `path` of `variant` (read off a name
/// `weights-<variant>.json` if not given) and prints its deviations.
fn validate_file(
    path: &Path,
    variant: Option<&'static str>,
    references: &[Solution],
    console: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    let name = match variant {
        Some(v) => v,
        None => path
            .file_stem()
            .and_then(|s| s.to_str())
            .and_then(|s| s.strip_prefix("weights-"))
            .and_then(|s| variant_name(s).ok())
            .ok_or_else(|| {
                format!(
                    "cannot tell the variant of {}: its name is not weights-<variant>.json; give it with --variant (a..f)",
                    path.display()
                )
            })?,
    };
    let variant = variant_of(name);
    let parameters: SavedParameters = read_json(path)?;
    let (maneuvers, _) = validate_variant(variant, &parameters, references)?;
    writeln!(
        console,
        "\n({}) {} from {}: deviations from the reference (Tsit5 rtol 1e-6)\n",
        variant.name,
        variant.title,
        path.display()
    )?;
    writeln!(
        console,
        "{:<4} {:>14} {:>14} {:>14} {:>16}",
        "", "d_max 0-10 s", "max |Δx| 10-15", "max |Δy| 10-15", "max |Δψ| 0-10 s"
    )?;
    for m in &maneuvers {
        writeln!(
            console,
            "{:<4} {:>12.3} m {:>12.3} m {:>12.3} m {:>12.4} rad",
            m.maneuver, m.d_max_10, m.from_10[0].max, m.from_10[1].max, m.to_10[2].max
        )?;
    }
    Ok(())
}

/// A variant's grey-box solutions on p1..p4.
type Validated = Vec<Solution>;

/// Every variant saved in `dir` (its parameters and record), validated
/// again, in the order of [`VARIANTS`]; the variants not trained yet are
/// named on `console`, and none trained is an error that says how to
/// train one.
fn saved_variants(
    dir: &Path,
    references: &[Solution],
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(Vec<VariantResult>, Vec<Validated>), Box<dyn Error>> {
    let mut results = Vec::new();
    let mut solutions = Vec::new();
    let mut missing = Vec::new();
    for variant in &VARIANTS {
        interrupt.check()?;
        let weights = dir.join(format!("weights-{}.json", variant.name));
        if !weights.exists() {
            missing.push(variant.name);
            continue;
        }
        let parameters: SavedParameters = read_json(&weights)?;
        let summary: TrainingSummary =
            read_json(&dir.join(format!("training-{}.json", variant.name)))?;
        let (maneuvers, sols) = validate_variant(variant, &parameters, references)?;
        let trained = Trained {
            record: summary.record,
            seconds: summary.seconds,
            parameters,
        };
        results.push(trained.result(variant, maneuvers));
        solutions.push(sols);
    }
    if results.is_empty() {
        return Err(format!(
            "no variant is trained yet in {}: train one first (gbm-vehicle train --variant a, or gbm-vehicle without a command for all)",
            dir.display()
        )
        .into());
    }
    if !missing.is_empty() {
        writeln!(
            console,
            "\nvariants not trained yet in {} (left out): {}",
            dir.display(),
            missing.join(", ")
        )?;
    }
    Ok((results, solutions))
}

/// Writes the study's report (`report.md`, `report.json`) to `dir` and
/// prints its table.
fn report(
    results: &[VariantResult],
    setup: &StudySetup,
    dir: &Path,
    console: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    let md = markdown(results, setup);
    write_atomic(&dir.join("report.md"), |w| w.write_all(md.as_bytes()))?;
    write_atomic(&dir.join("report.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, results).map_err(io::Error::other)
    })?;
    writeln!(console, "\n{md}")?;
    writeln!(
        console,
        "report written to {0}/report.md and {0}/report.json",
        dir.display()
    )?;
    Ok(())
}

/// Every variant trained again for each seed of `first..=last` (the run's
/// own seed reuses `results`), into `<dir>/seed-<k>/`; the median and
/// range per variant and maneuver in `<dir>/seeds.md` and `seeds.json`.
fn seeds(
    args: &Args,
    (first, last): (u64, u64),
    results: Vec<VariantResult>,
    references: &[Solution],
    dir: &Path,
    interrupt: &Interrupt,
    console: &mut impl Write,
) -> Result<(), Box<dyn Error>> {
    let mut runs = Vec::new();
    for seed in first..=last {
        if seed == args.seed {
            runs.push((seed, results.clone()));
            continue;
        }
        let folder = dir.join(format!("seed-{seed}"));
        std::fs::create_dir_all(&folder).map_err(|source| FileError {
            path: folder.clone(),
            source,
        })?;
        let setup = study_setup(args, seed);
        let (of_seed, _) = train_all(&setup, &folder, args.resume, references, interrupt, console)?;
        runs.push((seed, of_seed));
    }
    let summary = seed_summary(&runs);
    let md = seeds_markdown(&summary);
    write_atomic(&dir.join("seeds.md"), |w| w.write_all(md.as_bytes()))?;
    write_atomic(&dir.join("seeds.json"), |w| {
        serde_json::to_writer_pretty(&mut *w, &summary).map_err(io::Error::other)
    })?;
    writeln!(console, "\n{md}")?;
    writeln!(
        console,
        "seed summary written to {0}/seeds.md and {0}/seeds.json",
        dir.display()
    )?;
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

/// The study's figures in `out`: per variant its tracks on p1..p4 and its
/// normal loads along p2; the steering input of every maneuver, the d_max
/// of every variant on p1..p4, and the training histories.
fn study_figures(
    results: &[VariantResult],
    solutions: &[Vec<Solution>],
    references: &[Solution],
    out: &Path,
    interrupt: &Interrupt,
) -> Result<(), Box<dyn Error>> {
    for (result, solutions) in results.iter().zip(solutions) {
        for (((name, _), reference), sol) in Maneuver::ALL.iter().zip(references).zip(solutions) {
            let figure = ManeuverFigure {
                title: format!(
                    "({}) {name}: reference (blue) and grey box (red)",
                    result.name
                ),
                reference,
                grey_box: sol,
                mark: 10.0,
            };
            save_figure(
                &figure,
                out,
                &format!("track-{}-{name}", result.name),
                interrupt,
            )?;
        }
        let loads = NormalLoadFigure {
            title: format!("({}) p2: normal loads, physical and grey box", result.name),
            grey_box: &solutions[1],
        };
        save_figure(
            &loads,
            out,
            &format!("normal-loads-{}-p2", result.name),
            interrupt,
        )?;
    }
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
