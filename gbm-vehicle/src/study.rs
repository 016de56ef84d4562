//! The study beyond the paper: grey boxes that differ in what they learn,
//! what they see and how they are trained, each trained the same way and
//! validated on maneuvers outside its training set.
//!
//! The variants ([`VARIANTS`]): (a) the paper's grey box on p1; (b) the
//! invariant-preserving one ([`crate::components::ComponentInvariant`]: the
//! network gives `f_Rz`, and `f_Fz = m g − f_Rz` stays physics); (c) the
//! paper's with a prescaler fitted on the training trajectories; (d) the
//! paper's on p1 and the extra maneuvers p5 and p6; (e) the data of (d)
//! fitted by multiple shooting instead of the growing horizon; (f) the
//! invariant, the prescaler and the data of (d) together.
//!
//! Every variant is validated on p1..p4 over 0–15 s against the reference
//! model: the largest and RMS deviations of x, y and ψ over 0–10 s and
//! 10–15 s, and the largest `|f_Rz + f_Fz − m g|` along the trajectory.

use crate::Maneuver;
use crate::components::{ComponentInvariant, ComponentVehicle};
use crate::experiment::{SPAN, configure, options};
use crate::grey_box::{paper_experiment, paper_network};
use crate::training::Resumable;
use modia_runtime::ann::{Activation, FixedMlp, Mlp, Prescaled, Scaling};
use modia_runtime::train::{
    Adam, Dataset, Interrupt, Progress, Schedule, Settings, Shooting, Trainer, TrainingRecord,
    fit_prescaler,
};
use modia_runtime::{Method, Model, Options, SavedParameters, Simulation, Slots, Solution};
use std::error::Error;
use std::time::Instant;

/// One grey box of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variant {
    /// Its letter, `"a"` .. `"f"`.
    pub name: &'static str,
    /// What it is, in a few words.
    pub title: &'static str,
    /// The network gives `f_Rz` only; `f_Fz = m g − f_Rz` is physics.
    pub invariant: bool,
    /// The network's inputs go through an input map fitted to their range
    /// along the training trajectories, simulated with the physics, and its
    /// outputs are mapped from `[-1, 1]` onto the range of the physical
    /// loads there (a network that sees inputs of order one gives outputs of
    /// order one).
    pub prescaler: bool,
    /// The training maneuvers, by name.
    pub training: &'static [&'static str],
    /// Multiple shooting on the whole horizon instead of the growing one.
    pub shooting: Option<Shooting>,
}

/// Three trajectories: p1 and the extra maneuvers p5 and p6.
const THREE: &[&str] = &["p1", "p5", "p6"];

/// The variants (a) .. (f).
pub const VARIANTS: [Variant; 6] = [
    Variant {
        name: "a",
        title: "the paper's grey box, p1",
        invariant: false,
        prescaler: false,
        training: &["p1"],
        shooting: None,
    },
    Variant {
        name: "b",
        title: "invariant-preserving (f_Rz learned), p1",
        invariant: true,
        prescaler: false,
        training: &["p1"],
        shooting: None,
    },
    Variant {
        name: "c",
        title: "with a prescaler, p1",
        invariant: false,
        prescaler: true,
        training: &["p1"],
        shooting: None,
    },
    Variant {
        name: "d",
        title: "three trajectories (p1, p5, p6)",
        invariant: false,
        prescaler: false,
        training: THREE,
        shooting: None,
    },
    Variant {
        name: "e",
        title: "multiple shooting on p1, p5, p6",
        invariant: false,
        prescaler: false,
        training: THREE,
        shooting: Some(Shooting {
            segments: 4,
            penalty: 10.0,
            from_physics: true,
        }),
    },
    Variant {
        name: "f",
        title: "invariant, prescaler and p1, p5, p6",
        invariant: true,
        prescaler: true,
        training: THREE,
        shooting: None,
    },
];

/// Every maneuver of the study by name: the paper's p1..p4, then p5, p6.
pub const MANEUVERS: [(&str, Maneuver); 6] = [
    ("p1", Maneuver::P1),
    ("p2", Maneuver::P2),
    ("p3", Maneuver::P3),
    ("p4", Maneuver::P4),
    ("p5", Maneuver::P5),
    ("p6", Maneuver::P6),
];

/// The maneuver of the study called `name`.
pub fn maneuver(name: &str) -> Option<Maneuver> {
    MANEUVERS.iter().find(|(n, _)| *n == name).map(|&(_, m)| m)
}

/// The choices every variant is trained with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudySetup {
    /// Seed of every network's initial weights.
    pub seed: u64,
    /// Adam's step size.
    pub learning_rate: f64,
    /// `d_t` of the growing horizon, in m.
    pub threshold: f64,
    /// Steps after which a stage above `d_t` ends a run.
    pub max_stage_iterations: usize,
    /// Steps of a multiple-shooting run.
    pub shooting_iterations: usize,
    /// Tolerances of the training simulations (the paper's).
    pub rtol: f64,
    /// Absolute tolerance of the training simulations.
    pub atol: f64,
    /// The end of the training data in s (the paper's 10 s if `None`): a
    /// shorter horizon makes a short run.
    pub horizon: Option<f64>,
    /// How the training reports its progress.
    pub progress: Progress,
}

impl Default for StudySetup {
    /// The paper's run: seed 0, Adam 0.01, d_t = 1.5 m, Tsit5 at rtol 1e-3
    /// and atol 1e-6; at most 2000 steps per stage, 3000 steps of shooting.
    fn default() -> Self {
        StudySetup {
            seed: 0,
            learning_rate: 0.01,
            threshold: 1.5,
            max_stage_iterations: 2000,
            shooting_iterations: 3000,
            rtol: 1e-3,
            atol: 1e-6,
            horizon: None,
            progress: Progress::Log,
        }
    }
}

/// Deviations of one signal from the reference over one window.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Deviation {
    /// The largest absolute deviation.
    pub max: f64,
    /// The root mean square deviation on the 0.05 s grid.
    pub rms: f64,
}

/// A variant on one maneuver against the reference.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ManeuverResult {
    /// The maneuver's name.
    pub maneuver: String,
    /// Whether the variant was trained on it.
    pub trained_on: bool,
    /// x, y and ψ over 0–10 s.
    pub to_10: [Deviation; 3],
    /// x, y and ψ over 10–15 s.
    pub from_10: [Deviation; 3],
    /// `max(|Δx|, |Δy|)` over 0–10 s: the paper's d_max.
    pub d_max_10: f64,
    /// The largest `|f_Rz + f_Fz − m g|` along the trajectory, in N.
    pub load_sum: f64,
}

/// One trained variant.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct VariantResult {
    /// Its letter.
    pub name: String,
    /// What it is.
    pub title: String,
    /// The training's record (settings, stages, wall times, weights).
    pub record: TrainingRecord,
    /// Training wall time in seconds.
    pub seconds: f64,
    /// Every maneuver p1..p4.
    pub maneuvers: Vec<ManeuverResult>,
}

/// The paper's 9-10-10-k ReLU network with `outputs` outputs from `seed`.
fn network(outputs: usize, seed: u64) -> Mlp {
    Mlp::new(
        &[9, 10, 10, outputs],
        &[Activation::Relu, Activation::Relu, Activation::Identity],
    )
    .expect("valid sizes")
    .with_seed(seed)
}

/// The output map of a variant's network: with a prescaler, `[-1, 1]`
/// onto the range of the physical loads (`f_Rz`, and `f_Fz` unless
/// invariant) along the training maneuvers' first 10 s; for the invariant
/// network without one, newtons around the static rear load
/// `m g l_F/(l_F + l_R)` (it gives one load, the physics the other, so an
/// output near zero would put the whole weight on the front axle; its raw
/// inputs, m = 1450 among them, already give outputs of hundreds of
/// newtons, as the paper's network does); none for the paper's network.
fn output_scaling(variant: &Variant) -> Result<Option<Scaling>, Box<dyn Error>> {
    let loads: &[&str] = if variant.invariant {
        &["f_Rz"]
    } else {
        &["f_Rz", "f_Fz"]
    };
    if !variant.prescaler {
        if !variant.invariant {
            return Ok(None);
        }
        let physics = Simulation::new(ComponentVehicle);
        let p = physics.parameters();
        let at = |n: &str| {
            p[ComponentVehicle::PARAMETERS
                .iter()
                .position(|q| *q == n)
                .expect("a parameter")]
        };
        let rear = at("m") * at("g") * at("l_F") / (at("l_F") + at("l_R"));
        return Ok(Some(Scaling {
            offset: vec![rear],
            scale: vec![1.0],
        }));
    }
    let (mut lo, mut hi) = (
        vec![f64::INFINITY; loads.len()],
        vec![f64::NEG_INFINITY; loads.len()],
    );
    for name in variant.training {
        let m = maneuver(name).ok_or_else(|| format!("unknown maneuver {name}"))?;
        let mut sim = Simulation::new(ComponentVehicle);
        configure(&mut sim, &m)?;
        let sol = sim.simulate(0.0, 10.0, &options(&m, 1e-8, 1e-10, 0.05))?;
        for (j, load) in loads.iter().enumerate() {
            for &v in &sol[load] {
                lo[j] = lo[j].min(v);
                hi[j] = hi[j].max(v);
            }
        }
    }
    let (offset, scale) = lo
        .iter()
        .zip(&hi)
        .map(|(&a, &b)| (0.5 * (a + b), 2.0 / (b - a).max(1.0)))
        .unzip();
    Ok(Some(Scaling { offset, scale }))
}

/// Trains and validates `variant`; the grey-box solutions of p1..p4 are
/// returned beside the result, for figures.
pub fn run_variant(
    variant: &Variant,
    setup: &StudySetup,
    references: &[Solution],
    interrupt: &Interrupt,
) -> Result<(VariantResult, Vec<Solution>), Box<dyn Error>> {
    let trained = train_variant(variant, setup, None, interrupt)?;
    let (maneuvers, solutions) = validate_variant(variant, &trained.parameters, references)?;
    Ok((trained.result(variant, maneuvers), solutions))
}

/// A trained variant: what its training did, and every parameter of its
/// grey-box simulation (the network's weights among them), to save and to
/// load back for validation.
#[derive(Debug, Clone, PartialEq)]
pub struct Trained {
    /// The training's record (settings, stages, wall times, weights).
    pub record: TrainingRecord,
    /// Training wall time in seconds.
    pub seconds: f64,
    /// The simulation's parameters after training.
    pub parameters: SavedParameters,
}

impl Trained {
    /// The variant's result with its deviations on the maneuvers.
    pub fn result(self, variant: &Variant, maneuvers: Vec<ManeuverResult>) -> VariantResult {
        VariantResult {
            name: variant.name.into(),
            title: variant.title.into(),
            record: self.record,
            seconds: self.seconds,
            maneuvers,
        }
    }
}

/// Trains `variant` from `setup.seed`'s weights; with `checkpoint`, keeps
/// its training state in that file (every 100 steps and at every stage)
/// and, if asked, resumes from it.
pub fn train_variant(
    variant: &Variant,
    setup: &StudySetup,
    checkpoint: Option<Resumable<'_>>,
    interrupt: &Interrupt,
) -> Result<Trained, Box<dyn Error>> {
    with_grey_box(
        variant,
        setup.seed,
        Train {
            variant,
            setup,
            checkpoint,
            interrupt,
        },
    )
}

/// `variant`'s grey box with `parameters` (saved from its training) on
/// p1..p4 against `references`: the deviations, and the solutions.
pub fn validate_variant(
    variant: &Variant,
    parameters: &SavedParameters,
    references: &[Solution],
) -> Result<(Vec<ManeuverResult>, Vec<Solution>), Box<dyn Error>> {
    with_grey_box(
        variant,
        0,
        Validate {
            variant,
            parameters,
            references,
        },
    )
}

/// Work on a variant's grey-box simulation, whichever model and network
/// the variant has.
trait GreyBoxTask {
    /// What the work gives.
    type Output;
    /// Does the work on `sim`, whose network fills `slot`.
    fn run<M, S>(self, sim: Simulation<M, S>, slot: &str) -> Result<Self::Output, Box<dyn Error>>
    where
        M: Model + Clone + Send + Sync + 'static,
        S: Slots + Clone + Send + Sync + 'static;
}

/// Builds `variant`'s grey box (the network's initial weights from
/// `seed`) and hands it to `task`.
fn with_grey_box<T: GreyBoxTask>(
    variant: &Variant,
    seed: u64,
    task: T,
) -> Result<T::Output, Box<dyn Error>> {
    let net = match variant.invariant {
        true => network(1, seed),
        false => paper_network(seed),
    };
    let net = match output_scaling(variant)? {
        Some(s) => net.with_output_scaling(s)?,
        None => net,
    };
    let two = || FixedMlp::<9, 10, 2>::new(net.clone()).expect("9-10-10-2");
    let one = || FixedMlp::<9, 10, 1>::new(net.clone()).expect("9-10-10-1");
    let (both, rear) = ("load.fxz", "load.frz");
    match (variant.invariant, variant.prescaler) {
        (false, false) => task.run(Simulation::with_slots(ComponentVehicle, (two(),))?, both),
        (false, true) => task.run(
            Simulation::with_slots(ComponentVehicle, (Prescaled(two()),))?,
            both,
        ),
        (true, false) => task.run(Simulation::with_slots(ComponentInvariant, (one(),))?, rear),
        (true, true) => task.run(
            Simulation::with_slots(ComponentInvariant, (Prescaled(one()),))?,
            rear,
        ),
    }
}

/// The training options: the paper's tolerances, and every training
/// maneuver's steering kinks as stops.
fn training_options(variant: &Variant, setup: &StudySetup) -> Options {
    let mut stops: Vec<f64> = variant
        .training
        .iter()
        .filter_map(|n| maneuver(n))
        .flat_map(|m| m.breakpoints(SPAN.1))
        .collect();
    stops.sort_by(f64::total_cmp);
    stops.dedup();
    Options::default()
        .rtol(setup.rtol)
        .atol(setup.atol)
        .tstops(stops)
}

/// Training a variant.
struct Train<'a> {
    variant: &'a Variant,
    setup: &'a StudySetup,
    checkpoint: Option<Resumable<'a>>,
    interrupt: &'a Interrupt,
}

impl GreyBoxTask for Train<'_> {
    type Output = Trained;

    fn run<M, S>(self, mut sim: Simulation<M, S>, slot: &str) -> Result<Trained, Box<dyn Error>>
    where
        M: Model + Clone + Send + Sync + 'static,
        S: Slots + Clone + Send + Sync + 'static,
    {
        let Train {
            variant,
            setup,
            checkpoint,
            interrupt,
        } = self;
        let last = setup.horizon.unwrap_or(10.0);
        let experiments = variant
            .training
            .iter()
            .map(|n| {
                let m = maneuver(n).ok_or_else(|| format!("unknown maneuver {n}"))?;
                Ok(paper_experiment(n, &m)?.window(0.0, last))
            })
            .collect::<Result<Vec<_>, Box<dyn Error>>>()?;
        let data = Dataset::new(experiments)?;
        let opts = training_options(variant, setup);
        if variant.prescaler {
            let physics = Simulation::new(sim.model().clone());
            let scaling = fit_prescaler(&physics, &data, slot, &opts)?;
            sim.set_prescaler(slot, &scaling)?;
        }
        let wrt = modia_runtime::Wrt::param_range(sim.slot_weights(slot)?);
        let schedule = match variant.shooting {
            Some(_) => Schedule::Whole {
                iterations: setup.shooting_iterations,
                tolerance: 0.0,
            },
            None => Schedule::Growing {
                initial: 3,
                threshold: setup.threshold,
                max_stage_iterations: setup.max_stage_iterations,
            },
        };
        let settings = Settings {
            method: Method::Adjoint,
            schedule,
            shooting: variant.shooting,
            seed: setup.seed,
            ..Settings::default()
        };
        let started = Instant::now();
        let mut trainer =
            Trainer::new(&mut sim, &data, &wrt, &opts, Adam::new(setup.learning_rate))
                .settings(settings)
                .progress(setup.progress)
                .interrupt(interrupt.clone());
        if let Some(c) = checkpoint {
            trainer = trainer.checkpoints(c.path, 100, c.resume);
        }
        let training = trainer.run()?;
        interrupt.check()?;
        Ok(Trained {
            record: training.record,
            seconds: started.elapsed().as_secs_f64(),
            parameters: sim.save_parameters(),
        })
    }
}

/// Validating a variant's saved parameters.
struct Validate<'a> {
    variant: &'a Variant,
    parameters: &'a SavedParameters,
    references: &'a [Solution],
}

impl GreyBoxTask for Validate<'_> {
    type Output = (Vec<ManeuverResult>, Vec<Solution>);

    fn run<M, S>(
        self,
        mut sim: Simulation<M, S>,
        _slot: &str,
    ) -> Result<Self::Output, Box<dyn Error>>
    where
        M: Model + Clone + Send + Sync + 'static,
        S: Slots + Clone + Send + Sync + 'static,
    {
        sim.load_parameters(self.parameters)?;
        let mut maneuvers = Vec::new();
        let mut solutions = Vec::new();
        for ((name, m), reference) in Maneuver::ALL.iter().zip(self.references) {
            let mut grey = sim.clone();
            configure(&mut grey, m)?;
            let sol = grey.simulate(SPAN.0, SPAN.1, &options(m, 1e-6, 1e-9, 0.05))?;
            let mg = {
                let p = grey.parameters();
                let at = |n: &str| M::PARAMETERS.iter().position(|q| *q == n).map(|i| p[i]);
                at("m").unwrap_or(f64::NAN) * at("g").unwrap_or(f64::NAN)
            };
            maneuvers.push(compare(
                name,
                self.variant.training.contains(name),
                &sol,
                reference,
                mg,
            ));
            solutions.push(sol);
        }
        Ok((maneuvers, solutions))
    }
}

/// The deviations of `grey` from `reference` (the same 0.05 s grid).
pub fn compare(
    name: &str,
    trained_on: bool,
    grey: &Solution,
    reference: &Solution,
    mg: f64,
) -> ManeuverResult {
    let window = |signal: &str, inside: &dyn Fn(f64) -> bool| {
        let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
        for (k, &t) in grey.t().iter().enumerate() {
            if inside(t) {
                let d = (grey[signal][k] - reference[signal][k]).abs();
                max = max.max(d);
                sum += d * d;
                n += 1;
            }
        }
        Deviation {
            max,
            rms: (sum / n.max(1) as f64).sqrt(),
        }
    };
    let early = |t: f64| t <= 10.0 + 1e-9;
    let late = |t: f64| t > 10.0 + 1e-9;
    let to_10 = ["x", "y", "psi"].map(|s| window(s, &early));
    let from_10 = ["x", "y", "psi"].map(|s| window(s, &late));
    let load_sum = (0..grey.len())
        .map(|k| (grey["f_Rz"][k] + grey["f_Fz"][k] - mg).abs())
        .fold(0.0, f64::max);
    ManeuverResult {
        maneuver: name.into(),
        trained_on,
        d_max_10: to_10[0].max.max(to_10[1].max),
        to_10,
        from_10,
        load_sum,
    }
}

/// The report's table in Markdown: per variant and maneuver the paper's
/// d_max over 0–10 s (marked `*` where trained on), the largest x/y
/// deviation over 10–15 s, and the largest load-sum error; and the winner,
/// the variant with the smallest worst d_max(0–10 s) on p3 and p4.
pub fn markdown(results: &[VariantResult], setup: &StudySetup) -> String {
    let mut md = String::from("# The vehicle study\n\n");
    md += &format!(
        "Every variant trained with Adam {} (seed {}), gradients by the adjoint, Tsit5 at rtol {} and atol {}; growing horizons from 3 checkpoints with d_t = {} m and at most {} steps per stage; multiple shooting {} steps. Validated against the reference model (rtol 1e-8) on the 0.05 s grid of 0–15 s; `*` marks a training maneuver.\n\n",
        setup.learning_rate,
        setup.seed,
        setup.rtol,
        setup.atol,
        setup.threshold,
        setup.max_stage_iterations,
        setup.shooting_iterations
    );
    md += "| variant | steps | finished | time | d_max 0–10 s p1 | p2 | p3 | p4 | d_max 10–15 s p1 | p2 | p3 | p4 | largest f_Rz+f_Fz−mg |\n";
    md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in results {
        let cell =
            |m: &ManeuverResult, v: f64| format!("{:.2}{}", v, if m.trained_on { "*" } else { "" });
        let early: Vec<String> = r.maneuvers.iter().map(|m| cell(m, m.d_max_10)).collect();
        let late: Vec<String> = r
            .maneuvers
            .iter()
            .map(|m| cell(m, m.from_10[0].max.max(m.from_10[1].max)))
            .collect();
        let loads = r.maneuvers.iter().map(|m| m.load_sum).fold(0.0, f64::max);
        md += &format!(
            "| ({}) {} | {} | {} | {:.1} s | {} | {} | {:.3e} N |\n",
            r.name,
            r.title,
            r.record.iterations,
            if r.record.finished { "yes" } else { "no" },
            r.seconds,
            early.join(" | "),
            late.join(" | "),
            loads
        );
    }
    if let Some(best) = winner(results) {
        md += &format!(
            "\nWinner (smallest worst d_max 0–10 s on p3 and p4): ({}) {}.\n",
            best.name, best.title
        );
    }
    md
}

/// The variant with the smallest worst d_max(0–10 s) on p3 and p4.
pub fn winner(results: &[VariantResult]) -> Option<&VariantResult> {
    let worst = |r: &VariantResult| {
        (r.maneuvers.iter())
            .filter(|m| m.maneuver == "p3" || m.maneuver == "p4")
            .map(|m| m.d_max_10)
            .fold(0.0, f64::max)
    };
    results.iter().min_by(|a, b| worst(a).total_cmp(&worst(b)))
}

/// What a variant's training file (`training-<variant>.json`) holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainingSummary {
    /// Training wall time in seconds.
    pub seconds: f64,
    /// The training's record.
    pub record: TrainingRecord,
}

/// A figure's median and range over seeds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Spread {
    /// The median (of an even count, the mean of the middle two).
    pub median: f64,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (at least one, none NaN).
    pub fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        Spread {
            median: 0.5 * (v[(n - 1) / 2] + v[n / 2]),
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// One variant over several seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SeedSummary {
    /// Its letter.
    pub name: String,
    /// What it is.
    pub title: String,
    /// The seeds it was trained from.
    pub seeds: Vec<u64>,
    /// d_max over 0–10 s on p1..p4, in m.
    pub d_max_10: Vec<(String, Spread)>,
    /// The largest `|f_Rz + f_Fz − m g|` over the maneuvers, in N.
    pub load_sum: Spread,
}

/// The median and range of every variant's figures over the `runs`, one
/// per seed with the same variants in the same order.
pub fn seed_summary(runs: &[(u64, Vec<VariantResult>)]) -> Vec<SeedSummary> {
    let Some((_, first)) = runs.first() else {
        return Vec::new();
    };
    (0..first.len())
        .map(|i| {
            let of = |f: &dyn Fn(&VariantResult) -> f64| {
                Spread::of(&runs.iter().map(|(_, r)| f(&r[i])).collect::<Vec<_>>())
            };
            SeedSummary {
                name: first[i].name.clone(),
                title: first[i].title.clone(),
                seeds: runs.iter().map(|(s, _)| *s).collect(),
                d_max_10: (0..first[i].maneuvers.len())
                    .map(|j| {
                        let spread = of(&|r: &VariantResult| r.maneuvers[j].d_max_10);
                        (first[i].maneuvers[j].maneuver.clone(), spread)
                    })
                    .collect(),
                load_sum: of(&|r: &VariantResult| {
                    r.maneuvers.iter().map(|m| m.load_sum).fold(0.0, f64::max)
                }),
            }
        })
        .collect()
}

/// The seed summary as a Markdown table: per variant and maneuver the
/// median d_max over 0–10 s and its range.
pub fn seeds_markdown(summary: &[SeedSummary]) -> String {
    let seeds = summary.first().map_or(String::new(), |s| {
        let list: Vec<String> = s.seeds.iter().map(u64::to_string).collect();
        list.join(", ")
    });
    let mut md = format!(
        "# The vehicle study over seeds {seeds}\n\nd_max over 0–10 s in m: the median over the seeds, and the range (smallest–largest).\n\n"
    );
    md += "| variant | p1 | p2 | p3 | p4 | largest f_Rz+f_Fz−mg |\n|---|---|---|---|---|---|\n";
    for s in summary {
        let cells: Vec<String> = s
            .d_max_10
            .iter()
            .map(|(_, d)| format!("{:.2} ({:.2}–{:.2})", d.median, d.min, d.max))
            .collect();
        md += &format!(
            "| ({}) {} | {} | {:.1e} N (max {:.1e}) |\n",
            s.name,
            s.title,
            cells.join(" | "),
            s.load_sum.median,
            s.load_sum.max
        );
    }
    md
}
