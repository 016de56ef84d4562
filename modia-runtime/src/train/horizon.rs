//! The growing-horizon scheme (the grey-box paper's Eqs. 15 and 16):
//! optimise on the first checkpoints until the largest deviation `d_max`
//! is below a threshold, then add the next checkpoint and go on from the
//! parameters reached, until the whole trajectory is fitted.

use super::{Adam, Optimizer, OptimizerError};
use crate::error::num;
use crate::sensitivity::{CheckpointMse, Direction, GradientError, Loss, LossContext, Method, Wrt};
use crate::trajectory::Trajectory;
use crate::{Model, Options, Scalar, SimError, Simulation, Slots};
use std::cell::Cell;
use std::fmt;
use std::ops::ControlFlow;

/// What is simulated besides the [`Simulation`] (which holds the model,
/// its slots, the parameters and the initial values set by name): the
/// start time, the solver options (the training sets the save times), and
/// how gradients are computed.
#[derive(Debug, Clone, Copy)]
pub struct Setup<'a> {
    /// Start of every simulation.
    pub t0: f64,
    /// Solver options.
    pub options: &'a Options,
    /// Forward mode, the adjoint, or the cheaper of the two ([`Method`]).
    pub method: Method,
}

/// The data and the stopping rules of a growing-horizon training.
#[derive(Debug, Clone, PartialEq)]
pub struct GrowingHorizon {
    /// The whole horizon `C_final` (ascending checkpoints), the compared
    /// states `S` and the targets.
    pub data: CheckpointMse,
    /// `|C_init|`: the checkpoints of the first stage.
    pub initial: usize,
    /// `d_t`: a stage is done when `d_max` over its checkpoints is below it.
    pub threshold: f64,
    /// A stage still above the threshold after this many steps ends the
    /// training, unfinished.
    pub max_stage_iterations: usize,
}

/// One evaluation of the loss, reported to the observer of [`train`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Optimiser steps taken so far.
    pub iteration: usize,
    /// Checkpoints in the current horizon.
    pub checkpoints: usize,
    /// The MSE over them.
    pub loss: f64,
    /// The largest deviation over them.
    pub d_max: f64,
}

/// A stage that reached the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// Checkpoints in its horizon.
    pub checkpoints: usize,
    /// Its last checkpoint (the end of its simulations).
    pub horizon: f64,
    /// Optimiser steps it took.
    pub iterations: usize,
    /// The MSE when it ended.
    pub loss: f64,
    /// `d_max` when it ended, below the threshold.
    pub d_max: f64,
}

/// The outcome of [`train`]; the parameters are updated in place.
#[derive(Debug, Clone, PartialEq)]
pub struct Training {
    /// The stages that reached the threshold, in order.
    pub stages: Vec<Stage>,
    /// Optimiser steps in all.
    pub iterations: usize,
    /// Whether the last stage (the whole horizon) reached the threshold.
    pub finished: bool,
    /// The last evaluation.
    pub last: Iteration,
}

/// Why a training stopped with an error.
#[derive(Debug, Clone, PartialEq)]
pub enum TrainError {
    /// The request cannot be trained (e.g. initial values in `wrt`).
    Invalid(String),
    /// A simulation or gradient failed.
    Failed {
        /// Optimiser steps taken before.
        iteration: usize,
        /// Checkpoints in the horizon then.
        checkpoints: usize,
        /// What failed.
        source: GradientError,
    },
    /// The optimiser refused a step.
    Step {
        /// Optimiser steps taken before.
        iteration: usize,
        /// Checkpoints in the horizon then.
        checkpoints: usize,
        /// Why.
        source: OptimizerError,
    },
}

impl fmt::Display for TrainError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrainError::Invalid(m) => f.write_str(m),
            TrainError::Failed {
                iteration,
                checkpoints,
                source,
            } => write!(
                f,
                "training failed after {iteration} steps, with {checkpoints} checkpoints in the horizon: {source}"
            ),
            TrainError::Step {
                iteration,
                checkpoints,
                source,
            } => write!(
                f,
                "training stopped after {iteration} steps, with {checkpoints} checkpoints in the horizon: {source}"
            ),
        }
    }
}

impl std::error::Error for TrainError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TrainError::Invalid(_) => None,
            TrainError::Failed { source, .. } => Some(source),
            TrainError::Step { source, .. } => Some(source),
        }
    }
}

/// The checkpoint MSE (bound to the model) that also records `d_max` of the
/// last `f64` trajectory it evaluates: the `f64` solve whose loss is the
/// reported value, which every [`Method`] evaluates after its own
/// trajectories.
struct Tracked {
    mse: CheckpointMse,
    d_max: Cell<Option<f64>>,
}

impl Loss for Tracked {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        if T::PARTIALS == 0 {
            self.d_max.set(Some(self.mse.max_deviation(traj)?));
        }
        self.mse.eval(traj)
    }

    fn checkpoints(&self) -> Option<Vec<f64>> {
        self.mse.checkpoints()
    }
}

/// Checks the settings of a training before its first simulation: the
/// threshold, the start time and the optimiser.
fn check_settings(t0: f64, horizon: &GrowingHorizon, adam: &Adam) -> Result<(), TrainError> {
    let invalid = |m: String| Err(TrainError::Invalid(m));
    let d_t = horizon.threshold;
    if !(d_t.is_finite() && d_t > 0.0) {
        return invalid(format!(
            "the threshold d_t is {}; it must be positive and finite",
            num(d_t)
        ));
    }
    let first = horizon.data.times()[0];
    if !t0.is_finite() || t0 >= first {
        return invalid(format!(
            "the start time t0 = {} must be finite and before the first checkpoint ({})",
            num(t0),
            num(first)
        ));
    }
    adam.check_settings()
        .map_err(|e| TrainError::Invalid(e.to_string()))
}

/// Trains the parameters `wrt` of `sim` (entries of its flat parameter
/// vector, [`Simulation::parameters`]) by `adam` on a growing horizon;
/// `observe` sees every evaluation of the loss and may stop the training:
/// when it returns [`ControlFlow::Break`], `train` returns at once,
/// unfinished, with `sim` holding the parameters of that evaluation
/// (e.g. to save them when the user interrupts a long run).
///
/// Each evaluation is one gradient of [`Simulation::problem`] over the
/// current horizon (the simulations end at its last checkpoint) by
/// `setup.method`; `loss` and `d_max` are those of the `f64` solve. A
/// stage below the threshold adds the next checkpoint without a step. The
/// trained values are left in `sim` (physical parameters as if set by
/// name, weights as [`Simulation::set_weights`]).
///
/// Invalid settings (a threshold that is not positive and finite, names of
/// the data that are not states of the model, checkpoints outside the
/// span, a start time not before the first checkpoint, an optimiser
/// setting out of range) are refused before the first simulation, as
/// [`TrainError::Invalid`].
pub fn train<M: Model + Sync, S: Slots + Sync>(
    sim: &mut Simulation<M, S>,
    setup: &Setup<'_>,
    wrt: &Wrt,
    horizon: &GrowingHorizon,
    adam: &mut Adam,
    mut observe: impl FnMut(&Iteration) -> ControlFlow<()>,
) -> Result<Training, TrainError> {
    check_settings(setup.t0, horizon, adam)?;
    let invalid = |e: SimError| TrainError::Invalid(e.to_string());
    let all = horizon.data.times().len();
    let context = LossContext::of::<M>(setup.t0, horizon.data.times()[all - 1]);
    let data = horizon
        .data
        .bind(&context)
        .map_err(invalid)?
        .unwrap_or_else(|| horizon.data.clone());
    let params = sim.parameters();
    let indices: Vec<usize> = wrt
        .resolve::<M>(params.len())
        .map_err(invalid)?
        .into_iter()
        .map(|d| match d {
            Direction::Param(i) => Ok(i),
            Direction::Init(i) => Err(TrainError::Invalid(format!(
                "training adjusts parameters; the initial value of `{}` cannot be trained",
                M::STATES[i]
            ))),
        })
        .collect::<Result<_, _>>()?;
    let mut n = horizon.initial.clamp(1, all);
    let (mut iteration, mut stage_iterations) = (0, 0);
    let mut stages = Vec::new();
    let mut x: Vec<f64> = indices.iter().map(|&i| params[i]).collect();
    loop {
        let loss = Tracked {
            mse: data.first(n),
            d_max: Cell::new(None),
        };
        let t1 = loss.mse.times()[n - 1];
        let failed = |source: GradientError| TrainError::Failed {
            iteration,
            checkpoints: n,
            source,
        };
        let g = sim
            .problem(setup.t0, t1, setup.options)
            .map_err(|e| failed(e.into()))?
            .gradient(&loss, wrt, setup.method)
            .map_err(failed)?;
        let last = Iteration {
            iteration,
            checkpoints: n,
            loss: g.value,
            d_max: loss.d_max.get().unwrap_or(f64::INFINITY),
        };
        let stopped = observe(&last).is_break();
        if !stopped && last.d_max < horizon.threshold {
            stages.push(Stage {
                checkpoints: n,
                horizon: t1,
                iterations: stage_iterations,
                loss: last.loss,
                d_max: last.d_max,
            });
            if n == all {
                return Ok(Training {
                    stages,
                    iterations: iteration,
                    finished: true,
                    last,
                });
            }
            n += 1;
            stage_iterations = 0;
            continue;
        }
        if stopped || stage_iterations >= horizon.max_stage_iterations {
            return Ok(Training {
                stages,
                iterations: iteration,
                finished: false,
                last,
            });
        }
        adam.update(&mut x, &g.gradient)
            .map_err(|source| TrainError::Step {
                iteration,
                checkpoints: n,
                source,
            })?;
        for (&i, &xi) in indices.iter().zip(&x) {
            sim.set_entry(i, xi);
        }
        iteration += 1;
        stage_iterations += 1;
    }
}
