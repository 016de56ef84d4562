//! The loss of a whole dataset and its gradient: every experiment (or,
//! with multiple shooting, every segment of every experiment) is one
//! sensitivity problem of its own simulation, and their gradients run in
//! parallel on rayon's pool and are summed in a fixed order, so the result
//! does not depend on the number of threads.
//!
//! The value is the mean over every sample present in the dataset (the
//! paper's `l_MSE`, Eq. 10, over all experiments at once) of the weighted
//! squared differences, plus the continuity penalties of multiple shooting
//! and the L2 regulariser on the trained slot weights; `d_max` (Eq. 11) is
//! the largest deviation over every experiment.

use super::TrainError;
use super::dataset::{Dataset, Experiment};
use super::segments::{Segment, Segments};
use crate::sensitivity::{CheckpointMse, Direction, Loss, LossContext, Method};
use crate::trajectory::Trajectory;
use crate::{Model, Options, Scalar, SimError, Simulation, Slots, Wrt};
use rayon::prelude::*;
use std::cell::{Cell, RefCell};
use std::collections::HashMap;

/// How the measured variables are weighted.
///
/// Every variable's squared differences are multiplied by the dataset's
/// weight for it ([`Experiment::weighted`], 1 by default) and, where a
/// noise level σ is given ([`Experiment::with_noise`]), by `1/σ²`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Fit {
    /// Differences in the variables' own units (the paper's MSE).
    #[default]
    Mse,
    /// Differences divided by each variable's scale in the data
    /// ([`Dataset::scales`]: its standard deviation over every
    /// experiment), so that metres and radians can be mixed.
    Normalised,
}

/// Multiple shooting: every experiment's samples are split into
/// `segments` consecutive groups of (nearly) equal size, each simulated
/// from its own initial state, an extra unknown of the training
/// (initialised from the data where the state is measured at the
/// segment's start, from a simulation otherwise); the squared jump of each
/// state between a segment's end and the next one's start (divided by the
/// state's squared scale in the data where it is measured) is added to the
/// data's squared differences `penalty` times, before the mean over the
/// samples, so that the data shape the first steps and continuity is
/// enforced as the fit closes the gaps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Shooting {
    /// Segments per experiment (1 is single shooting).
    pub segments: usize,
    /// Weight of the continuity penalty.
    pub penalty: f64,
    /// Start the segments whose state is not measured from a simulation
    /// with every slot's physics instead of the model being trained: a
    /// grey box whose untrained network drives far off would otherwise put
    /// its later segments where the data never was.
    #[serde(default)]
    pub from_physics: bool,
}

/// One evaluation of the dataset's loss.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The loss: the data's mean squared difference, the continuity
    /// penalties and the regulariser.
    pub value: f64,
    /// The data part alone (the weighted MSE over every sample present).
    pub mse: f64,
    /// The largest deviation over every experiment and sample (in the
    /// variables' units, unweighted).
    pub d_max: f64,
    /// The largest jump between consecutive shooting segments (0 without).
    pub defect: f64,
    /// The gradient with respect to the unknowns (trained parameters,
    /// then the segments' initial states).
    pub gradient: Vec<f64>,
    /// The method that ran for the first problem.
    pub method: Method,
}

/// A dataset bound to a model: one simulation per experiment, the loss
/// layout and the unknowns.
pub(crate) struct Objective<M, S> {
    sims: Vec<Simulation<M, S>>,
    losses: Vec<CheckpointMse>,
    segments: Segments,
    /// Unmeasured segment states come from the slots' physics.
    from_physics: bool,
    trained: Vec<usize>,
    /// The column of each trained entry among the unknowns.
    columns: HashMap<usize, usize>,
    /// The trained entries as directions, and with every initial state.
    wrt: Wrt,
    wrt_with_init: Wrt,
    regularised: Vec<bool>,
    l2: f64,
    penalty: f64,
    scales: Vec<f64>,
    options: Options,
    method: Method,
}

/// The loss of one segment: its data part (divided by the number of
/// samples of the whole dataset) and the continuity penalty towards the
/// next segment's initial state. The `f64` evaluation records `d_max` and
/// the final state. Its data are bound when it is built.
struct SegmentLoss {
    data: Option<CheckpointMse>,
    samples: f64,
    next: Option<(Vec<f64>, Vec<f64>)>,
    d_max: Cell<f64>,
    last: RefCell<Vec<f64>>,
}

impl Loss for SegmentLoss {
    fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
        let mut sum = T::zero();
        if let Some(data) = &self.data {
            sum += data.sum_of_squares(traj)? / self.samples;
            if T::PARTIALS == 0 {
                self.d_max.set(data.max_deviation(traj)?);
            }
        }
        let x = traj.final_state();
        if let Some((target, weights)) = &self.next {
            for ((&xi, &s), &w) in x.iter().zip(target).zip(weights) {
                let d = xi - s;
                sum += d * d * w;
            }
        }
        if T::PARTIALS == 0 {
            *self.last.borrow_mut() = x.iter().map(Scalar::value).collect();
        }
        Ok(sum)
    }

    fn checkpoints(&self) -> Option<Vec<f64>> {
        Some(
            self.data
                .as_ref()
                .map_or(Vec::new(), |d| d.times().to_vec()),
        )
    }

    fn observed(&self) -> Vec<usize> {
        self.data.as_ref().map_or(Vec::new(), Loss::observed)
    }
}

/// What one segment's problem gave.
struct Part {
    value: f64,
    d_max: f64,
    last: Vec<f64>,
    directions: Vec<Direction>,
    gradient: Vec<f64>,
    method: Method,
}

impl<M: Model + Clone + Sync, S: Slots + Clone + Sync> Objective<M, S> {
    /// Binds `data` to the simulation `sim` (its parameters, slots and
    /// initial values are every experiment's starting point; each
    /// experiment's overrides go on top), training the entries `trained` of
    /// the flat parameter vector, weighted by `fit`, with an L2 penalty
    /// `l2·Σθ²` on the trained slot weights and optional multiple shooting.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        sim: &Simulation<M, S>,
        data: &Dataset,
        trained: Vec<usize>,
        fit: Fit,
        l2: f64,
        shooting: Option<Shooting>,
        options: &Options,
        method: Method,
    ) -> Result<Self, TrainError> {
        data.check::<M>().map_err(TrainError::Data)?;
        let scales = data.scales();
        let scale_of = |name: &str| {
            scales
                .iter()
                .find(|(n, _)| n == name)
                .map_or(1.0, |(_, s)| *s)
        };
        let mut sims = Vec::new();
        let mut losses = Vec::new();
        for e in data.experiments() {
            let mut s = sim.clone();
            for (name, v) in e.parameters() {
                let i = crate::error::lookup("parameter", M::PARAMETERS, name)
                    .map_err(|e| TrainError::Invalid(e.to_string()))?;
                if trained.contains(&i) {
                    return Err(TrainError::Invalid(format!(
                        "experiment `{}` sets parameter `{name}`, which is trained",
                        e.name()
                    )));
                }
                s.set(name, *v)
                    .map_err(|e| TrainError::Invalid(e.to_string()))?;
            }
            for (name, v) in e.init() {
                s.set_init(name, *v)
                    .map_err(|e| TrainError::Invalid(e.to_string()))?;
            }
            sims.push(s);
            losses.push(experiment_loss(e, fit, &scale_of)?);
        }
        let n_params = M::PARAMETERS.len();
        let regularised = trained.iter().map(|&i| i >= n_params).collect();
        let shooting = shooting.unwrap_or(Shooting {
            segments: 1,
            penalty: 0.0,
            from_physics: false,
        });
        let segments = Segments::new(data, shooting.segments, M::STATES.len())?;
        let state_scales = M::STATES
            .iter()
            .map(|s| 1.0 / scale_of(s).powi(2))
            .collect();
        let wrt = (trained.iter()).fold(Wrt::default(), |w, &i| w.and(Wrt::param_range(i..i + 1)));
        Ok(Objective {
            sims,
            losses,
            segments,
            from_physics: shooting.from_physics,
            columns: trained.iter().enumerate().map(|(j, &i)| (i, j)).collect(),
            wrt_with_init: wrt.clone().and(Wrt::all_init()),
            wrt,
            trained,
            regularised,
            l2,
            penalty: shooting.penalty,
            scales: state_scales,
            options: options.clone(),
            method,
        })
    }

    /// Sets entry `i` of every experiment's flat parameter vector (an
    /// entry that is not trained, e.g. a refitted input map).
    pub(crate) fn set_entry(&mut self, i: usize, value: f64) {
        for sim in &mut self.sims {
            sim.set_entry(i, value);
        }
    }

    /// The segments' initial states in the unknowns, from the data where
    /// the state is measured at the segment's start, and elsewhere from a
    /// simulation of the experiment at the current parameters (or with the
    /// slots' physics, [`Shooting::from_physics`]).
    pub(crate) fn initial_segment_states(&self, data: &Dataset) -> Result<Vec<f64>, TrainError> {
        let mut out = Vec::with_capacity(self.segments.extra_unknowns());
        for (e, experiment) in data.experiments().iter().enumerate() {
            let starts = self.segments.starts(e);
            if starts.is_empty() {
                continue;
            }
            let sim = &self.sims[e];
            let opts = self.options.clone().dense(false).saveat(starts.to_vec());
            let span = (experiment.t0(), *starts.last().expect("not empty"));
            let solved = if self.from_physics {
                let physics = sim.physics();
                let p = physics.parameters();
                physics.initial_state(span.0).and_then(|x0| {
                    crate::solve(physics.model(), &(), &p, &x0, span.0, span.1, &opts)
                })
            } else {
                let p = sim.parameters();
                sim.initial_state(span.0).and_then(|x0| {
                    crate::solve(sim.model(), sim.slots(), &p, &x0, span.0, span.1, &opts)
                })
            };
            let traj = solved.map_err(|source| TrainError::Failed {
                iteration: 0,
                checkpoints: 0,
                source: source.into(),
            })?;
            for (k, &t) in starts.iter().enumerate() {
                let mut x = traj.saved(k).to_vec();
                for (i, name) in M::STATES.iter().enumerate() {
                    if let Some(v) = sample_at(experiment, name, t) {
                        x[i] = v;
                    }
                }
                out.extend(x);
            }
        }
        Ok(out)
    }

    /// The loss and gradient at the unknowns `u` over the first `horizon`
    /// samples of every experiment (all of them for `None`); `iteration`
    /// and the horizon go into errors.
    pub(crate) fn evaluate(
        &self,
        u: &[f64],
        horizon: Option<usize>,
        iteration: usize,
    ) -> Result<Evaluation, TrainError> {
        let (theta, states) = u.split_at(self.trained.len());
        let active = self.segments.active(horizon);
        let samples: usize = active
            .iter()
            .map(|s| self.segment_data(s).map_or(0, |d| d.samples()))
            .sum();
        let samples = samples.max(1) as f64;
        let n = M::STATES.len();
        let parts = active
            .par_iter()
            .map(|seg| self.part(seg, theta, states, samples))
            .collect::<Vec<_>>();
        let mut value = 0.0;
        let mut mse = 0.0;
        let mut d_max = 0.0f64;
        let mut defect = 0.0f64;
        let mut gradient = vec![0.0; u.len()];
        let mut method = self.method;
        for (k, (seg, part)) in active.iter().zip(parts).enumerate() {
            let part = part.map_err(|source| TrainError::Failed {
                iteration,
                checkpoints: horizon.unwrap_or(0),
                source,
            })?;
            if k == 0 {
                method = part.method;
            }
            value += part.value;
            d_max = d_max.max(part.d_max);
            for (d, g) in part.directions.iter().zip(&part.gradient) {
                let j = match *d {
                    Direction::Param(i) => self.columns.get(&i).copied(),
                    Direction::Init(i) => seg.unknown.map(|at| theta.len() + at + i),
                };
                gradient[j.expect("a direction of the segment's problem")] += g;
            }
            let mut jump = 0.0;
            if let Some(next) = seg.next_unknown {
                let target = &states[next..next + n];
                for (i, (&x, &s)) in part.last.iter().zip(target).enumerate() {
                    let w = self.jump_weight(i, samples);
                    gradient[theta.len() + next + i] -= 2.0 * w * (x - s);
                    jump += w * (x - s) * (x - s);
                    defect = defect.max((x - s).abs());
                }
            }
            mse += part.value - jump;
        }
        for (j, (&t, &r)) in theta.iter().zip(&self.regularised).enumerate() {
            if r {
                value += self.l2 * t * t;
                gradient[j] += 2.0 * self.l2 * t;
            }
        }
        Ok(Evaluation {
            value,
            mse,
            d_max,
            defect,
            gradient,
            method,
        })
    }

    /// The weight of the squared jump of state `i` between segments: the
    /// penalty over the state's squared scale, per sample like the data
    /// (so that the data, not continuity alone, shape the first steps).
    fn jump_weight(&self, i: usize, samples: f64) -> f64 {
        self.penalty * self.scales[i] / samples
    }

    /// The data of segment `seg` (its samples within the horizon).
    fn segment_data(&self, seg: &Segment) -> Option<CheckpointMse> {
        let loss = &self.losses[seg.experiment];
        let rows = loss.targets()[seg.samples.clone()].to_vec();
        if rows.iter().flatten().all(Option::is_none) {
            return None;
        }
        let names: Vec<&str> = loss.names().iter().map(String::as_str).collect();
        let times = loss.times()[seg.samples.clone()].to_vec();
        CheckpointMse::with_gaps(&names, times, rows)
            .and_then(|l| l.weighted(loss.weights()))
            .ok()
    }

    /// The problem of one segment at the trained parameters `theta` and
    /// the segments' initial states `states`.
    fn part(
        &self,
        seg: &Segment,
        theta: &[f64],
        states: &[f64],
        samples: f64,
    ) -> Result<Part, crate::GradientError> {
        let n = M::STATES.len();
        let mut sim = self.sims[seg.experiment].clone();
        for (&i, &v) in self.trained.iter().zip(theta) {
            sim.set_entry(i, v);
        }
        let mut wrt = &self.wrt;
        if let Some(at) = seg.unknown {
            for (i, name) in M::STATES.iter().enumerate() {
                sim.set_init(name, states[at + i])?;
            }
            wrt = &self.wrt_with_init;
        }
        let next = seg.next_unknown.map(|at| {
            let weights = (0..n).map(|i| self.jump_weight(i, samples)).collect();
            (states[at..at + n].to_vec(), weights)
        });
        // Bound here, so that the problem evaluates this loss itself (its
        // default `bind`) and its cells see the `f64` solve.
        let context = LossContext::of::<M>(seg.start, seg.end);
        let data = match self.segment_data(seg) {
            Some(d) => Some(d.bind(&context)?.unwrap_or(d)),
            None => None,
        };
        let loss = SegmentLoss {
            data,
            samples,
            next,
            d_max: Cell::new(0.0),
            last: RefCell::new(Vec::new()),
        };
        let prob = sim.problem(seg.start, seg.end, &self.options)?;
        let g = prob.gradient(&loss, wrt, self.method)?;
        Ok(Part {
            value: g.value,
            d_max: loss.d_max.get(),
            last: loss.last.borrow().clone(),
            directions: g.directions,
            gradient: g.gradient,
            method: g.method,
        })
    }
}

/// The sample of variable `name` at time `t` in `e`, if it measured one.
fn sample_at(e: &Experiment, name: &str, t: f64) -> Option<f64> {
    let j = e.variables().iter().position(|v| v == name)?;
    let k = e.times().iter().position(|&s| s == t)?;
    e.samples()[k][j]
}

/// The checkpoint MSE of one experiment, weighted by `fit`.
fn experiment_loss(
    e: &Experiment,
    fit: Fit,
    scale_of: &dyn Fn(&str) -> f64,
) -> Result<CheckpointMse, TrainError> {
    let names: Vec<&str> = e.variables().iter().map(String::as_str).collect();
    let weights: Vec<f64> = names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let noise = e.noise().map_or(1.0, |s| 1.0 / (s[j] * s[j]));
            let scale = match fit {
                Fit::Mse => 1.0,
                Fit::Normalised => 1.0 / scale_of(name).powi(2),
            };
            e.weights()[j] * noise * scale
        })
        .collect();
    CheckpointMse::with_gaps(&names, e.times().to_vec(), e.samples().to_vec())
        .and_then(|l| l.weighted(&weights))
        .map_err(|err| TrainError::Invalid(format!("experiment `{}`: {err}", e.name())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::Oscillator;

    /// x and v of the oscillator at w = 1 every 0.5 s to 6 s, v missing
    /// at every third sample.
    fn data() -> Dataset {
        let times: Vec<f64> = (1..=12).map(|k| 0.5 * k as f64).collect();
        let samples = times
            .iter()
            .enumerate()
            .map(|(k, t)| vec![Some(t.cos()), (k % 3 != 0).then(|| -t.sin())])
            .collect();
        let e = Experiment::new("swing", &["x", "v"], times, samples).unwrap();
        Dataset::new(vec![e]).unwrap()
    }

    #[test]
    fn the_gradient_with_shooting_segments_matches_central_differences() {
        let mut sim = Simulation::new(Oscillator);
        sim.set("w2", 1.4).unwrap();
        let opts = Options::default().rtol(1e-12).atol(1e-14);
        let shooting = Shooting {
            segments: 3,
            penalty: 2.0,
            from_physics: false,
        };
        for method in [Method::Forward { width: 8 }, Method::Adjoint] {
            let objective = Objective::new(
                &sim,
                &data(),
                vec![1],
                Fit::Normalised,
                0.0,
                Some(shooting),
                &opts,
                method,
            )
            .unwrap();
            let mut u = vec![1.4];
            u.extend(objective.initial_segment_states(&data()).unwrap());
            // Two segment states (x, v) for segments 1 and 2, off their data.
            assert_eq!(u.len(), 5);
            for (k, d) in u.iter_mut().enumerate().skip(1) {
                *d += 0.05 * k as f64;
            }
            for horizon in [None, Some(7)] {
                let e = objective.evaluate(&u, horizon, 0).unwrap();
                let h = 1e-6;
                for j in 0..u.len() {
                    let (mut up, mut down) = (u.clone(), u.clone());
                    up[j] += h;
                    down[j] -= h;
                    let fd = (objective.evaluate(&up, horizon, 0).unwrap().value
                        - objective.evaluate(&down, horizon, 0).unwrap().value)
                        / (2.0 * h);
                    assert!(
                        (e.gradient[j] - fd).abs() <= 1e-6 * fd.abs().max(1e-3),
                        "{method:?}, horizon {horizon:?}, unknown {j}: {} vs {fd}",
                        e.gradient[j]
                    );
                }
            }
        }
    }

    #[test]
    fn unmeasured_segment_states_come_from_the_physics_when_asked() {
        use crate::ann::{Activation, Mlp};
        use crate::test_models::Decay;
        // x at 0.5, 1, ..., 3 s, missing where segments 1 and 2 start (1 s
        // and 2 s); the network's rate θ x with θ = 0.1, the physics' 0.8 x.
        let times: Vec<f64> = (1..=6).map(|k| 0.5 * k as f64).collect();
        let samples = times
            .iter()
            .map(|&t| vec![(t != 1.0 && t != 2.0).then(|| 2.0 * (-0.8 * t).exp())])
            .collect();
        let data = Dataset::new(vec![
            Experiment::new("decay", &["x"], times, samples).unwrap(),
        ])
        .unwrap();
        let net = Mlp::new(&[1, 1], &[Activation::Identity]).unwrap();
        let mut sim = Simulation::with_slots(Decay, (net,)).unwrap();
        sim.set_weights(&[0.1, 0.0]).unwrap();
        let opts = Options::default().rtol(1e-10).atol(1e-12);
        let starts = |from_physics| {
            let shooting = Shooting {
                segments: 3,
                penalty: 1.0,
                from_physics,
            };
            Objective::new(
                &sim,
                &data,
                vec![1],
                Fit::Mse,
                0.0,
                Some(shooting),
                &opts,
                Method::Adjoint,
            )
            .unwrap()
            .initial_segment_states(&data)
            .unwrap()
        };
        for (from_physics, rate) in [(true, 0.8f64), (false, 0.1)] {
            let x = starts(from_physics);
            assert_eq!(x.len(), 2);
            for (x, t) in x.iter().zip([1.0, 2.0]) {
                let exact = 2.0 * (-rate * t).exp();
                assert!(
                    (x - exact).abs() < 1e-8,
                    "{from_physics}: {x} against {exact}"
                );
            }
        }
    }
}
