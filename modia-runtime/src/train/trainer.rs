//! The training loop: a [`Trainer`] fits the trained entries of a
//! [`Simulation`]'s flat parameter vector (slot weights, physical
//! parameters) to a [`Dataset`] with an [`Optimizer`], over the whole
//! horizon at once or a growing one, with single or multiple shooting, and
//! saves its whole state so that an interrupted run resumes exactly.

use super::checkpoint::{self, Identity, State};
use super::dataset::{Dataset, DatasetError};
use super::interrupt::Interrupt;
use super::objective::{Evaluation, Fit, Objective, Shooting};
use super::optimizer::{OptimizerError, StepError, StepOutcome};
use super::prescaler::fit_range;
use super::progress::{Display, Progress};
use super::record::{StageRecord, TrainingRecord};
use super::{Bounds, Optimizer};
use crate::files::FileError;
use crate::sensitivity::{Direction, GradientError, Method};
use crate::{Model, Options, Simulation, Slots, Wrt};
use std::fmt;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How much of the data each optimiser step sees.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Schedule {
    /// Every sample at once, for at most `iterations` steps; the run is
    /// finished when the largest gradient entry is below `tolerance` or
    /// the optimiser reports that it cannot improve.
    Whole {
        /// The budget of optimiser steps.
        iterations: usize,
        /// The gradient tolerance (largest entry, absolute).
        tolerance: f64,
    },
    /// The grey-box paper's growing horizon (its Eqs. 15 and 16) over every
    /// experiment at once: fit the first `initial` samples of each, and
    /// whenever `d_max` is below `threshold`, add the next sample of each;
    /// a stage still above the threshold after `max_stage_iterations`
    /// steps ends the run unfinished.
    Growing {
        /// `|C_init|`: samples per experiment in the first stage.
        initial: usize,
        /// `d_t`, in the variables' units.
        threshold: f64,
        /// The budget of steps per stage.
        max_stage_iterations: usize,
    },
}

/// What is trained and how; recorded with the run and part of what a
/// checkpoint must match.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// How gradients are computed ([`Method`]).
    pub method: Method,
    /// How the variables are weighted.
    pub fit: Fit,
    /// Weight `λ` of the L2 regulariser `λ·Σθ²` on the trained slot weights.
    pub l2: f64,
    /// Whole or growing horizon.
    pub schedule: Schedule,
    /// Multiple shooting, or single shooting (`None`).
    pub shooting: Option<Shooting>,
    /// Refit the input map of this slot (an [`crate::ann::Prescaled`]
    /// network) at every new stage of a growing horizon to the range of its
    /// inputs along the experiments up to the stage's horizon, simulated
    /// with the physics ([`super::fit_prescaler`]); the network's first
    /// layer absorbs the change, so the loss is the same just after.
    pub refit_prescaler: Option<String>,
    /// The seed of the run's random choices (the network's initial weights
    /// are the user's; this records it): part of the record.
    pub seed: u64,
}

impl Default for Settings {
    /// The adjoint (or forward mode, whichever is cheaper), the plain MSE,
    /// no regulariser, 1000 steps on the whole horizon, single shooting.
    fn default() -> Self {
        Settings {
            method: Method::Auto,
            fit: Fit::Mse,
            l2: 0.0,
            schedule: Schedule::Whole {
                iterations: 1000,
                tolerance: 1e-10,
            },
            shooting: None,
            refit_prescaler: None,
            seed: 0,
        }
    }
}

impl Settings {
    /// Checks the settings before any simulation: the threshold positive
    /// and finite, tolerances and weights finite and not negative, at least
    /// one sample in the first stage and one shooting segment.
    pub fn check(&self) -> Result<(), TrainError> {
        let invalid = |m: String| Err(TrainError::Invalid(m));
        let num = crate::error::num;
        match self.schedule {
            Schedule::Growing {
                initial, threshold, ..
            } => {
                if !(threshold.is_finite() && threshold > 0.0) {
                    return invalid(format!(
                        "the threshold d_t is {}; it must be positive and finite",
                        num(threshold)
                    ));
                }
                if initial == 0 {
                    return invalid("a growing horizon starts with at least one sample".into());
                }
            }
            Schedule::Whole { tolerance, .. } => {
                if !(tolerance.is_finite() && tolerance >= 0.0) {
                    return invalid(format!(
                        "the gradient tolerance is {}; it must be finite and not negative",
                        num(tolerance)
                    ));
                }
            }
        }
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return invalid(format!(
                "the L2 weight is {}; it must be finite and not negative",
                num(self.l2)
            ));
        }
        if let Some(s) = self.shooting {
            if s.segments == 0 {
                return invalid(
                    "multiple shooting needs at least one segment per experiment".into(),
                );
            }
            if !(s.penalty.is_finite() && s.penalty >= 0.0) {
                return invalid(format!(
                    "the continuity penalty is {}; it must be finite and not negative",
                    num(s.penalty)
                ));
            }
        }
        Ok(())
    }
}

/// One evaluation of the loss, as the observer of a [`Trainer`] sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Optimiser steps taken so far.
    pub iteration: usize,
    /// Samples per experiment in the current horizon (`None`: all).
    pub horizon: Option<usize>,
    /// The loss ([`Evaluation::value`]).
    pub loss: f64,
    /// The largest deviation over every experiment.
    pub d_max: f64,
    /// The largest jump between shooting segments.
    pub defect: f64,
}

/// The outcome of a run; the trained values are in the simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Training {
    /// The stages that ended, in order.
    pub stages: Vec<StageRecord>,
    /// Optimiser steps in all.
    pub iterations: usize,
    /// Whether the run reached its goal.
    pub finished: bool,
    /// Whether it stopped early (a signal, or the observer), with its
    /// state in the checkpoint file if there is one.
    pub interrupted: bool,
    /// The last evaluation.
    pub last: Iteration,
    /// The record of the run.
    pub record: TrainingRecord,
}

/// Why a run stopped with an error.
#[derive(Debug)]
pub enum TrainError {
    /// The request cannot be trained (settings, names, shapes).
    Invalid(String),
    /// The dataset does not fit the model.
    Data(DatasetError),
    /// A simulation or gradient failed.
    Failed {
        /// Optimiser steps taken before.
        iteration: usize,
        /// Samples per experiment in the horizon then (0: all).
        checkpoints: usize,
        /// What failed.
        source: GradientError,
    },
    /// The optimiser refused a step.
    Step {
        /// Optimiser steps taken before.
        iteration: usize,
        /// Why.
        source: OptimizerError,
    },
    /// A checkpoint cannot be resumed from.
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A file could not be written.
    File(FileError),
}

impl fmt::Display for TrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrainError::Invalid(m) => f.write_str(m),
            TrainError::Data(e) => write!(f, "{e}"),
            TrainError::Failed {
                iteration,
                checkpoints,
                source,
            } => {
                write!(f, "training failed after {iteration} steps")?;
                if *checkpoints > 0 {
                    write!(
                        f,
                        ", with {checkpoints} samples per experiment in the horizon"
                    )?;
                }
                write!(f, ": {source}")
            }
            TrainError::Step { iteration, source } => {
                write!(f, "training stopped after {iteration} steps: {source}")
            }
            TrainError::Checkpoint { path, message } => {
                write!(f, "checkpoint {}: {message}", path.display())
            }
            TrainError::File(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for TrainError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TrainError::Invalid(_) | TrainError::Checkpoint { .. } => None,
            TrainError::Data(e) => Some(e),
            TrainError::Failed { source, .. } => Some(source),
            TrainError::Step { source, .. } => Some(source),
            TrainError::File(e) => Some(e),
        }
    }
}

/// The loss and its gradient at the optimiser's variables `z` (the first
/// `k` bounded, the segment states free).
fn evaluate<M, S>(
    objective: &Objective<M, S>,
    bounds: &Bounds,
    k: usize,
    z: &[f64],
    horizon: Option<usize>,
    iteration: usize,
) -> Result<Evaluation, TrainError>
where
    M: Model + Clone + Sync,
    S: Slots + Clone + Sync,
{
    let mut u = bounds.to_constrained(&z[..k]);
    u.extend_from_slice(&z[k..]);
    let mut e = objective.evaluate(&u, horizon, iteration)?;
    let pulled = bounds.pull_back(&z[..k], &e.gradient[..k]);
    e.gradient[..k].copy_from_slice(&pulled);
    Ok(e)
}

/// What sees every evaluation of a run, and may stop it.
type Observer<'a> = dyn FnMut(&Iteration) -> ControlFlow<()> + 'a;

/// Where a run keeps its state.
#[derive(Debug, Clone, PartialEq)]
struct Checkpoints {
    path: PathBuf,
    every: usize,
    resume: bool,
}

/// A training run: the simulation whose entries `wrt` are trained on a
/// dataset by an optimiser (see the [module docs](super) for an example).
///
/// Built with [`Trainer::new`] and the settings, then [`Trainer::run`].
pub struct Trainer<'a, M, S, O> {
    sim: &'a mut Simulation<M, S>,
    data: &'a Dataset,
    wrt: &'a Wrt,
    options: &'a Options,
    optimizer: O,
    settings: Settings,
    bounds: Option<Bounds>,
    checkpoints: Option<Checkpoints>,
    interrupt: Option<Interrupt>,
    progress: Progress,
    observer: Option<Box<Observer<'a>>>,
}

impl<'a, M, S, O> Trainer<'a, M, S, O>
where
    M: Model + Clone + Sync,
    S: Slots + Clone + Sync,
    O: Optimizer,
{
    /// A run training the entries `wrt` of `sim` (parameters only: slot
    /// weights, physical parameters) on `data`, simulated with `options`
    /// (the losses set the save times), stepped by `optimizer`, with the
    /// default [`Settings`].
    pub fn new(
        sim: &'a mut Simulation<M, S>,
        data: &'a Dataset,
        wrt: &'a Wrt,
        options: &'a Options,
        optimizer: O,
    ) -> Self {
        Trainer {
            sim,
            data,
            wrt,
            options,
            optimizer,
            settings: Settings::default(),
            bounds: None,
            checkpoints: None,
            interrupt: None,
            progress: Progress::Quiet,
            observer: None,
        }
    }

    /// The run's settings.
    pub fn settings(mut self, settings: Settings) -> Self {
        self.settings = settings;
        self
    }

    /// Bounds on the trained entries, one per entry of `wrt` (the
    /// optimiser steps in unconstrained variables, see [`Bounds`]).
    pub fn bounds(mut self, bounds: Bounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Writes the run's state to `path` after every stage, every `every`
    /// steps (0: only after stages) and when it stops; with `resume`, a run
    /// whose checkpoint exists continues from it (to the bit-identical
    /// result of an uninterrupted run), and a checkpoint of another run is
    /// an error.
    pub fn checkpoints(mut self, path: impl AsRef<Path>, every: usize, resume: bool) -> Self {
        self.checkpoints = Some(Checkpoints {
            path: path.as_ref().to_owned(),
            every,
            resume,
        });
        self
    }

    /// Stops cleanly on SIGINT or SIGTERM (see [`Interrupt`]): the state
    /// is saved to the checkpoint file and the run returns, interrupted.
    pub fn interrupt(mut self, interrupt: Interrupt) -> Self {
        self.interrupt = Some(interrupt);
        self
    }

    /// How progress is shown (quiet by default).
    pub fn progress(mut self, progress: Progress) -> Self {
        self.progress = progress;
        self
    }

    /// Calls `observe` with every evaluation; when it returns
    /// [`ControlFlow::Break`], the run stops there as if interrupted.
    pub fn observe(mut self, observe: impl FnMut(&Iteration) -> ControlFlow<()> + 'a) -> Self {
        self.observer = Some(Box::new(observe));
        self
    }

    /// Runs the training. The trained values are left in the simulation
    /// (physical parameters as if set by name, weights as
    /// [`Simulation::set_weights`]), also when the run stops early.
    pub fn run(mut self) -> Result<Training, TrainError> {
        let trained = self.trained()?;
        let mut objective = Objective::new(
            self.sim,
            self.data,
            trained.clone(),
            self.settings.fit,
            self.settings.l2,
            self.settings.shooting,
            self.options,
            self.settings.method,
        )?;
        self.settings.check()?;
        self.optimizer
            .check_settings()
            .map_err(|e| TrainError::Invalid(e.to_string()))?;
        let identity = self.identity(&trained)?;
        let bounds = match self.bounds.take() {
            Some(b) if b.bounds().len() != trained.len() => {
                return Err(TrainError::Invalid(format!(
                    "{} bounds were given for {} trained entries",
                    b.bounds().len(),
                    trained.len()
                )));
            }
            Some(b) => b,
            None => Bounds::free(trained.len()),
        };
        let resumed = match &self.checkpoints {
            Some(c) if c.resume => checkpoint::read(&c.path, &identity)?,
            _ => None,
        };
        let mut state = match resumed {
            Some(state) => {
                self.optimizer
                    .restore(&state.optimizer)
                    .map_err(|e| TrainError::Checkpoint {
                        path: self.checkpoints.as_ref().expect("resumed").path.clone(),
                        message: e.to_string(),
                    })?;
                state
            }
            None => self.fresh_state(&objective, &trained, &bounds)?,
        };
        for &(i, v) in &state.fixed {
            objective.set_entry(i, v);
            self.sim.set_entry(i, v);
        }
        let result = self.iterate(&mut objective, &trained, &bounds, &identity, &mut state);
        // Whatever happened, the simulation holds the values reached.
        let (theta, _) = state.variables.split_at(trained.len());
        let theta = bounds.to_constrained(theta);
        for (&i, &v) in trained.iter().zip(&theta) {
            self.sim.set_entry(i, v);
        }
        let (last, finished, interrupted) = result?;
        Ok(Training {
            stages: state.stages.clone(),
            iterations: state.iteration,
            finished,
            interrupted,
            last,
            record: TrainingRecord {
                model: M::NAME.into(),
                settings: identity.settings.clone(),
                optimizer: self.optimizer.name().into(),
                dataset: identity.dataset,
                experiments: self
                    .data
                    .experiments()
                    .iter()
                    .map(|e| e.name().to_string())
                    .collect(),
                stages: state.stages.clone(),
                iterations: state.iteration,
                finished,
                seconds: state.seconds,
                trained: (identity.trained.iter().cloned())
                    .zip(theta.iter().copied())
                    .collect(),
            },
        })
    }

    /// The trained entries of the flat parameter vector.
    fn trained(&self) -> Result<Vec<usize>, TrainError> {
        let n = self.sim.parameters().len();
        self.wrt
            .resolve::<M>(n)
            .map_err(|e| TrainError::Invalid(e.to_string()))?
            .into_iter()
            .map(|d| match d {
                Direction::Param(i) => Ok(i),
                Direction::Init(i) => Err(TrainError::Invalid(format!(
                    "training adjusts parameters; the initial value of `{}` cannot be \
                     trained (give it per experiment, or use multiple shooting)",
                    M::STATES[i]
                ))),
            })
            .collect()
    }

    /// What identifies this run in a checkpoint.
    fn identity(&self, trained: &[usize]) -> Result<Identity, TrainError> {
        let names = self.sim.parameter_names();
        let settings = serde_json::to_value(&self.settings)
            .map_err(|e| TrainError::Invalid(format!("the settings cannot be recorded: {e}")))?;
        Ok(Identity {
            model: M::NAME.into(),
            trained: trained.iter().map(|&i| names[i].clone()).collect(),
            dataset: self.data.fingerprint(),
            settings,
            optimizer: self.optimizer.name().into(),
        })
    }

    /// The state of a run that starts now.
    fn fresh_state(
        &self,
        objective: &Objective<M, S>,
        trained: &[usize],
        bounds: &Bounds,
    ) -> Result<State, TrainError> {
        let p = self.sim.parameters();
        let theta: Vec<f64> = trained.iter().map(|&i| p[i]).collect();
        let mut variables = bounds
            .to_unconstrained(&theta)
            .map_err(|source| TrainError::Step {
                iteration: 0,
                source,
            })?;
        variables.extend(objective.initial_segment_states(self.data)?);
        let horizon = match self.settings.schedule {
            Schedule::Whole { .. } => None,
            Schedule::Growing { initial, .. } => Some(initial.max(1)),
        };
        Ok(State {
            variables,
            optimizer: self.optimizer.state(),
            horizon,
            iteration: 0,
            stage_iterations: 0,
            stages: Vec::new(),
            seconds: 0.0,
            ended: None,
            fixed: Vec::new(),
        })
    }

    /// The loop; returns the last evaluation, whether the run finished and
    /// whether it was interrupted.
    fn iterate(
        &mut self,
        objective: &mut Objective<M, S>,
        trained: &[usize],
        bounds: &Bounds,
        identity: &Identity,
        state: &mut State,
    ) -> Result<(Iteration, bool, bool), TrainError> {
        let k = trained.len();
        let longest = (self.data.experiments().iter())
            .map(|e| e.times().len())
            .max()
            .unwrap_or(1);
        let stages = match self.settings.schedule {
            Schedule::Whole { .. } => 1,
            Schedule::Growing { initial, .. } => longest + 1 - initial.clamp(1, longest),
        };
        let mut display = Display::new(self.progress, stages);
        let started = Instant::now();
        let seconds_before = state.seconds;
        let mut stage_started = Instant::now();
        loop {
            let e = evaluate(
                objective,
                bounds,
                k,
                &state.variables,
                state.horizon,
                state.iteration,
            )?;
            let last = Iteration {
                iteration: state.iteration,
                horizon: state.horizon,
                loss: e.value,
                d_max: e.d_max,
                defect: e.defect,
            };
            state.seconds = seconds_before + started.elapsed().as_secs_f64();
            if let Some(finished) = state.ended {
                display.finish("already ended (resumed from its checkpoint)");
                return Ok((last, finished, false));
            }
            let rate = state.iteration as f64 / state.seconds.max(1e-9);
            display.iteration(&last, state.stages.len(), rate);
            let stopped = self.observer.as_mut().is_some_and(|o| o(&last).is_break())
                || self.interrupt.as_ref().is_some_and(|i| i.check().is_err());
            if stopped {
                self.save(identity, state)?;
                let how = match &self.checkpoints {
                    Some(c) => format!(
                        "stopped after {} steps; resume from {}",
                        state.iteration,
                        c.path.display()
                    ),
                    None => format!("stopped after {} steps", state.iteration),
                };
                display.finish(&how);
                return Ok((last, false, true));
            }
            let stage_done = match self.settings.schedule {
                Schedule::Whole { .. } => false,
                Schedule::Growing { threshold, .. } => last.d_max < threshold,
            };
            if stage_done {
                display.stage(state.stages.len(), &last);
                state.stages.push(StageRecord {
                    horizon: state.horizon,
                    iterations: state.stage_iterations,
                    loss: last.loss,
                    d_max: last.d_max,
                    seconds: stage_started.elapsed().as_secs_f64(),
                });
                stage_started = Instant::now();
                state.stage_iterations = 0;
                let h = state.horizon.unwrap_or(longest);
                if h >= longest {
                    state.ended = Some(true);
                    self.save(identity, state)?;
                    display.finish("finished");
                    return Ok((last, true, false));
                }
                state.horizon = Some(h + 1);
                if let Some(slot) = self.settings.refit_prescaler.clone() {
                    self.refit(objective, trained, bounds, state, &slot)?;
                }
                self.save(identity, state)?;
                continue;
            }
            let (budget, converged) = match self.settings.schedule {
                Schedule::Whole {
                    iterations,
                    tolerance,
                } => (iterations, e.gradient.iter().all(|g| g.abs() < tolerance)),
                Schedule::Growing {
                    max_stage_iterations,
                    ..
                } => (max_stage_iterations, false),
            };
            let over = state.stage_iterations >= budget;
            let mut outcome = StepOutcome::Moved;
            if !converged && !over {
                let horizon = state.horizon;
                let iteration = state.iteration;
                let mut trial = |z: &[f64]| {
                    evaluate(objective, bounds, k, z, horizon, iteration)
                        .map(|e| (e.value, e.gradient))
                };
                outcome = self
                    .optimizer
                    .step(&mut state.variables, e.value, &e.gradient, &mut trial)
                    .map_err(|err| match err {
                        StepError::Optimizer(source) => TrainError::Step { iteration, source },
                        StepError::Objective(e) => e,
                    })?;
                state.iteration += 1;
                state.stage_iterations += 1;
                state.optimizer = self.optimizer.state();
            }
            if converged || over || outcome == StepOutcome::Converged {
                let finished = matches!(self.settings.schedule, Schedule::Whole { .. })
                    && (converged || outcome == StepOutcome::Converged);
                if matches!(self.settings.schedule, Schedule::Whole { .. }) {
                    state.stages.push(StageRecord {
                        horizon: None,
                        iterations: state.stage_iterations,
                        loss: last.loss,
                        d_max: last.d_max,
                        seconds: stage_started.elapsed().as_secs_f64(),
                    });
                }
                state.ended = Some(finished);
                self.save(identity, state)?;
                display.finish(if finished { "finished" } else { "out of steps" });
                return Ok((last, finished, false));
            }
            if let Some(c) = &self.checkpoints
                && c.every > 0
                && state.iteration.is_multiple_of(c.every)
            {
                self.save(identity, state)?;
            }
        }
    }

    /// Refits the input map of slot `slot` to the range of its inputs along
    /// the experiments (simulated with the physics) up to the horizon of
    /// `state`; the network absorbs the change, so the loss stays.
    fn refit(
        &mut self,
        objective: &mut Objective<M, S>,
        trained: &[usize],
        bounds: &Bounds,
        state: &mut State,
        slot: &str,
    ) -> Result<(), TrainError> {
        let k = trained.len();
        let scaling = fit_range(
            &self.sim.physics(),
            self.data,
            slot,
            self.options,
            state.horizon,
        )?;
        let mut sim = self.sim.clone();
        let theta = bounds.to_constrained(&state.variables[..k]);
        for (&i, &v) in trained.iter().zip(&theta) {
            sim.set_entry(i, v);
        }
        let n = M::PARAMETERS.len();
        let (index, range, fixed) = sim
            .slot_layout(slot)
            .map_err(|e| TrainError::Invalid(e.to_string()))?;
        let mut w = sim.weights().to_vec();
        let part = &mut w[range.start - n..range.end - n];
        if !sim
            .slots()
            .remap_inputs(index, part, &scaling.offset, &scaling.scale)
        {
            return Err(TrainError::Invalid(format!(
                "slot `{slot}` has no input map to refit (wrap its network in ann::Prescaled)"
            )));
        }
        let theta: Vec<f64> = trained
            .iter()
            .zip(&theta)
            .map(|(&i, &v)| if i >= n { w[i - n] } else { v })
            .collect();
        let z = bounds
            .to_unconstrained(&theta)
            .map_err(|source| TrainError::Step {
                iteration: state.iteration,
                source,
            })?;
        state.variables[..k].copy_from_slice(&z);
        state.fixed = (range.start..range.start + fixed)
            .map(|i| (i, w[i - n]))
            .collect();
        for &(i, v) in &state.fixed {
            objective.set_entry(i, v);
            self.sim.set_entry(i, v);
        }
        Ok(())
    }

    /// Writes the state if the run has a checkpoint file.
    fn save(&self, identity: &Identity, state: &State) -> Result<(), TrainError> {
        match &self.checkpoints {
            Some(c) => checkpoint::write(&c.path, identity, state),
            None => Ok(()),
        }
    }
}
