//! Gradients of losses by the discrete adjoint of Tsit5: one `f64` solve
//! forward, one sweep backward through its steps.
//!
//! Forward mode ([`Method::Forward`](super::Method::Forward)) costs one
//! solve in `N`-wide dual numbers per `N` directions, so a network's
//! hundreds of weights cost tens of solves. The adjoint
//! ([`Method::Adjoint`](super::Method::Adjoint)) costs one forward solve
//! and one backward sweep whatever the number of weights, and returns the
//! same [`Gradient`].
//!
//! ```
//! use modia_runtime::{CheckpointMse, ErrorNorm, Method, Options, Simulation, Wrt, model};
//!
//! model! {
//!     model Drag {
//!         param mass = 1.0, c = 0.5;
//!         var v(init = 10.0);
//!         equations { mass * der(v) = -c * v; }
//!     }
//! }
//!
//! let loss = CheckpointMse::new(&["v"], vec![1.0, 2.0], vec![vec![6.0], vec![3.0]])?;
//! let wrt = Wrt::params(&["mass", "c"]).and(Wrt::init(&["v"]));
//! let opts = Options::default().error_norm(ErrorNorm::ValuesOnly);
//! let sim = Simulation::new(Drag);
//! let prob = sim.problem(0.0, 2.0, &opts)?;
//! let adjoint = prob.gradient(&loss, &wrt, Method::Adjoint)?;
//! let forward = prob.gradient(&loss, &wrt, Method::Forward { width: 4 })?;
//! for (a, f) in adjoint.gradient.iter().zip(&forward.gradient) {
//!     assert!((a - f).abs() < 1e-10 * f.abs());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # What is differentiated
//!
//! The exact derivative of the solution with the steps the forward solve
//! took (the step sizes held fixed, as in every discrete adjoint). With
//! [`crate::ErrorNorm::ValuesOnly`] the steps are chosen for the values,
//! and the gradient is the one forward mode computes with that norm, to
//! rounding. With the default [`crate::ErrorNorm::WithPartials`], the
//! forward solve runs in `Dual64`, seeded along one fixed pseudo-random
//! combination of the requested directions, and its step-size control
//! measures that directional derivative too: steps chosen for the values
//! alone can leave the sensitivities unstable (on the grey-box vehicle at
//! rtol 1e-3 the gradient is then off by a factor of 10¹⁰), while a random
//! direction excites every sensitivity the gradient needs. Forward mode's
//! passes take their own steps, so the two agree to the tolerance.
//!
//! # How
//!
//! The forward solve keeps its dense output, which holds every step's
//! start and its seven stage derivatives `kᵢ = f(tᵢ, Yᵢ)`. The loss is
//! differentiated with respect to the saved states and the final state
//! (forward mode over the loss alone), then the sweep runs through the
//! steps backwards: a save inside a step feeds its adjoint into the step
//! start and the stages through the interpolant's weights, the step's end
//! feeds the stages through the Runge–Kutta matrix, and each stage pulls
//! its adjoint `k̄ᵢ` back through `f`: `Ȳᵢ = (∂f/∂x)ᵀ k̄ᵢ` and
//! `p̄ += (∂f/∂p)ᵀ k̄ᵢ`, with the stage times of the forward solve (just
//! below a stop for the stages that end on it, just above it for the first
//! stage after it).
//!
//! The vector–Jacobian products of `f` come from forward-mode evaluations
//! with sixteen seeded lanes: the states, the outputs of the slots with
//! weights, and the physical parameters asked for. A slot with weights is
//! evaluated in `f64` there, its outputs `y` seeded and its inputs' partials
//! `∂v/∂lane` recorded; its own VJP ([`Slot::vjp`](crate::Slot::vjp),
//! backpropagation for [`crate::ann::Mlp`]) turns `ȳ = (∂f/∂y)ᵀ k̄` into
//! `w̄` and `v̄`, and `v̄` reaches the states and parameters through the
//! recorded partials. So the network never runs in dual numbers in the
//! sweep, and its weights cost one backpropagation per stage whatever
//! their number. This needs each slot with weights to be evaluated once
//! per right-hand side, so such a slot inside an algebraic loop is refused
//! (use forward mode there).

use super::gradient::{
    Direction, Gradient, GradientError, Loss, Wrt, check_init, finished, loss_options, prepare,
};
use crate::slots::{SlotShape, Weights};
use crate::solvers::integrate::{above, below};
use crate::solvers::tsit5::{A, C, STAGES, dense_weights};
use crate::trajectory::Trajectory;
use crate::{ErrorNorm, Model, Options, Scalar, SimError, Slots, Solver, solve};
use num_dual::{Dual64, DualSVec64};
use rand::{RngExt, SeedableRng};
use std::cell::{Cell, RefCell};

/// Directions per forward-mode evaluation in the sweep.
const LANES: usize = 16;

/// The dual number of those evaluations.
type Lane = DualSVec64<LANES>;

/// The value and gradient of `loss` of the solve of `model` from `t0` to
/// `t1` with respect to `wrt`, by the discrete adjoint of Tsit5.
///
/// Arguments as for the forward mode's `gradient`; the options must select
/// [`Solver::Tsit5`] (adaptive or fixed-step). The loss sees the states at
/// its checkpoints (or the options' save points) and the final state; its
/// trajectory has no dense output. [`Gradient::passes`] is 1 and
/// [`Gradient::stats`] the work of the forward solve; see the
/// [module docs](self) for what is differentiated.
#[allow(clippy::too_many_arguments)]
pub(crate) fn adjoint_gradient<M: Model, S: Slots, L: Loss>(
    model: &M,
    slots: &S,
    p: &[f64],
    init: &[Option<f64>],
    t0: f64,
    t1: f64,
    opts: &Options,
    wrt: &Wrt,
    loss: &L,
) -> Result<Gradient, GradientError> {
    let dirs = prepare::<M>(p, wrt)?;
    if !matches!(opts.solver, Solver::Tsit5) {
        return Err(SimError::InvalidOptions(format!(
            "the adjoint gradient runs Tsit5 only, the options select {:?}; use forward mode (sensitivity::gradient) for other solvers",
            opts.solver
        ))
        .into());
    }
    let problem = Adjoint::new(model, slots, p, &dirs)?;
    let o = loss_options::<M, L>(opts, loss, t0, t1)?.dense(true);
    let traj = problem.forward(t0, t1, init, &o)?;
    let value = loss.eval(&traj)?;
    let (saved_bar, final_bar) = state_adjoints(loss, &traj)?;
    let plan = o.plan(t0, t1, traj.n_states(), &model.time_events(p))?;
    let mut sweep = problem.sweep();
    let x0_bar = sweep.run(&traj, &plan.stops, &saved_bar, &final_bar)?;
    let mut grad = problem.initial_state_part(init, &x0_bar);
    for (g, d) in grad.iter_mut().zip(&dirs) {
        if let Direction::Param(i) = *d {
            *g += sweep.p_bar[i];
        }
    }
    let mut stats = traj.stats();
    stats.derivative_evaluations += sweep.evaluations;
    finished::<M>(Gradient {
        value,
        gradient: grad,
        directions: dirs,
        method: super::Method::Adjoint,
        passes: 1,
        value_spread: 0.0,
        stats,
        pass_stats: vec![traj.stats()],
    })
}

/// `∂loss/∂x` at every saved point (`len·n` entries) and at the final state.
fn state_adjoints<L: Loss>(
    loss: &L,
    traj: &Trajectory<f64>,
) -> Result<(Vec<f64>, Vec<f64>), SimError> {
    let n = traj.n_states();
    let saved = traj.states();
    let total = saved.len() + n;
    let mut bar = vec![0.0; total];
    let constant = |v: &[f64]| v.iter().map(|&x| Lane::constant(x)).collect();
    let mut seeded = Trajectory::new(
        n,
        traj.times().to_vec(),
        constant(saved),
        traj.final_time(),
        constant(traj.final_state()),
        traj.stats(),
        None,
    );
    for start in (0..total).step_by(LANES) {
        let end = total.min(start + LANES);
        for k in start..end {
            entry(&mut seeded, k).eps = unit(k - start).eps;
        }
        let l = loss.eval(&seeded)?;
        for (j, b) in bar[start..end].iter_mut().enumerate() {
            *b = l.partial(j);
        }
        for k in start..end {
            let x = entry(&mut seeded, k);
            *x = Lane::constant(x.re);
        }
    }
    let final_bar = bar.split_off(saved.len());
    Ok((bar, final_bar))
}

/// Entry `k` of the saved states of `traj`, then of its final state.
fn entry(traj: &mut Trajectory<Lane>, k: usize) -> &mut Lane {
    let (saved, last) = traj.states_mut();
    let len = saved.len();
    if k < len {
        &mut saved[k]
    } else {
        &mut last[k - len]
    }
}

/// What the adjoint of one problem needs besides the trajectory.
struct Adjoint<'a, M, S> {
    model: &'a M,
    slots: &'a S,
    p: &'a [f64],
    dirs: &'a [Direction],
    /// Shape of each slot of the set, in the model's slot order.
    shapes: Vec<SlotShape>,
    /// The physical parameters asked for.
    physical: Vec<usize>,
}

impl<'a, M: Model, S: Slots> Adjoint<'a, M, S> {
    fn new(
        model: &'a M,
        slots: &'a S,
        p: &'a [f64],
        dirs: &'a [Direction],
    ) -> Result<Self, GradientError> {
        let n_phys = M::PARAMETERS.len();
        let count = model.structure().slots.len();
        let shapes: Vec<SlotShape> = (0..count)
            .map(|s| {
                slots.shape(s).unwrap_or(SlotShape {
                    inputs: 0,
                    outputs: 0,
                    weights: 0,
                })
            })
            .collect();
        for (info, shape) in model.structure().slots.iter().zip(&shapes) {
            if shape.weights > 0 && info.algebraic_loop.is_some() {
                return Err(SimError::InvalidOptions(format!(
                    "slot `{}` of model {} lies in an algebraic loop; the adjoint gradient needs slots with weights outside loops (use forward mode, sensitivity::gradient)",
                    info.name,
                    M::NAME
                ))
                .into());
            }
        }
        let mut physical: Vec<usize> = dirs
            .iter()
            .filter_map(|d| match *d {
                Direction::Param(i) if i < n_phys => Some(i),
                _ => None,
            })
            .collect();
        physical.sort_unstable();
        physical.dedup();
        Ok(Adjoint {
            model,
            slots,
            p,
            dirs,
            shapes,
            physical,
        })
    }

    /// The forward solve whose steps the sweep runs back through, with
    /// its dense output: in `Dual64`, seeded along the probe direction
    /// unless the options measure values only, so that the step-size
    /// control keeps the sensitivities accurate. (Unseeded, the dual solve
    /// still computes its values as forward mode does: dual division
    /// multiplies by the reciprocal, so an `f64` solve can differ in the
    /// last bits and then take slightly different steps.)
    fn forward(
        &self,
        t0: f64,
        t1: f64,
        init: &[Option<f64>],
        opts: &Options,
    ) -> Result<Trajectory<f64>, GradientError> {
        let n = M::STATES.len();
        check_init::<M>(init)?;
        let probe = match opts.error_norm {
            ErrorNorm::ValuesOnly => vec![0.0; self.dirs.len()],
            ErrorNorm::WithPartials => probe_direction(self.dirs.len()),
        };
        let mut p: Vec<Dual64> = self.p.iter().map(|&v| Dual64::from(v)).collect();
        for (d, &r) in self.dirs.iter().zip(&probe) {
            if let Direction::Param(i) = *d {
                p[i] += Dual64::new(0.0, r);
            }
        }
        let mut x0 = vec![Dual64::from(0.0); n];
        self.model.initial_state(&p, &mut x0);
        for (x, given) in x0.iter_mut().zip(init) {
            if let Some(v) = given {
                *x = Dual64::from(*v);
            }
        }
        for (d, &r) in self.dirs.iter().zip(&probe) {
            if let Direction::Init(i) = *d {
                x0[i] += Dual64::new(0.0, r);
            }
        }
        let x0_values: Vec<f64> = x0.iter().map(Scalar::value).collect();
        self.model
            .check_initial(t0, &x0_values, self.p, self.slots)
            .map_err(|source| SimError::Model { t: t0, source })?;
        Ok(solve(self.model, self.slots, &p, &x0, t0, t1, opts)?.values())
    }

    /// The gradient's part through the initial state: `x̄₀` itself for
    /// initial values asked for, `(∂x₀/∂p)ᵀ x̄₀` through the `init`
    /// expressions of the states not given in `init`.
    fn initial_state_part(&self, init: &[Option<f64>], x0_bar: &[f64]) -> Vec<f64> {
        let n = x0_bar.len();
        let mut grad = vec![0.0; self.dirs.len()];
        let params: Vec<(usize, usize)> = self
            .dirs
            .iter()
            .enumerate()
            .filter_map(|(j, d)| match *d {
                Direction::Param(i) => Some((j, i)),
                Direction::Init(_) => None,
            })
            .collect();
        for chunk in params.chunks(LANES) {
            let mut pt: Vec<Lane> = self.p.iter().map(|&v| Lane::constant(v)).collect();
            for (lane, &(_, i)) in chunk.iter().enumerate() {
                pt[i] += unit(lane);
            }
            let mut x0 = vec![Lane::constant(0.0); n];
            self.model.initial_state(&pt, &mut x0);
            for (lane, &(j, _)) in chunk.iter().enumerate() {
                grad[j] = (0..n)
                    .filter(|&s| init[s].is_none())
                    .map(|s| x0[s].partial(lane) * x0_bar[s])
                    .sum();
            }
        }
        for (g, d) in grad.iter_mut().zip(self.dirs) {
            if let Direction::Init(i) = *d {
                *g = x0_bar[i];
            }
        }
        grad
    }

    /// The seeded lanes of every evaluation of the sweep: the states, the
    /// outputs of the slots with weights, and the physical parameters
    /// asked for.
    fn lanes(&self) -> Vec<Seed> {
        let n = M::STATES.len();
        let outputs: usize = self.weighted().map(|(_, shape)| shape.outputs).sum();
        (0..n)
            .map(Seed::State)
            .chain((0..outputs).map(Seed::Output))
            .chain(self.physical.iter().map(|&i| Seed::Param(i)))
            .collect()
    }

    /// The slots with weights, with their shapes.
    fn weighted(&self) -> impl Iterator<Item = (usize, &SlotShape)> {
        self.shapes
            .iter()
            .enumerate()
            .filter(|(_, s)| s.weights > 0)
    }

    /// A backward sweep with zero parameter adjoints.
    fn sweep(&self) -> Sweep<'_, 'a, M, S> {
        let n = M::STATES.len();
        let lanes = self.lanes();
        let seeded = Seeded::new(
            self.slots,
            &self.p[M::PARAMETERS.len()..],
            &self.shapes,
            n,
            lanes.len(),
        );
        Sweep {
            problem: self,
            inputs_bar: vec![0.0; seeded.input_count],
            outputs_bar: Vec::new(),
            lane_values: vec![0.0; lanes.len()],
            units: (0..LANES).map(unit).collect(),
            lanes,
            seeded,
            p_lanes: self.p.iter().map(|&v| Lane::constant(v)).collect(),
            x: vec![Lane::constant(0.0); n],
            dx: vec![Lane::constant(0.0); n],
            p_bar: vec![0.0; self.p.len()],
            evaluations: 0,
        }
    }
}

/// One seeded lane of a right-hand-side evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seed {
    /// State `i`.
    State(usize),
    /// Output `k` of the outputs of all slots with weights, slot after slot.
    Output(usize),
    /// Entry `i` of the parameter vector.
    Param(usize),
}

/// A fixed pseudo-random direction in the space of `d` directions, with
/// entries `±1/√d`: every sensitivity the gradient needs is excited along
/// it (with probability one), so a step that keeps it accurate keeps them
/// accurate, at the cost of one `Dual64` solve.
fn probe_direction(d: usize) -> Vec<f64> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(0x5eed);
    let size = 1.0 / (d.max(1) as f64).sqrt();
    (0..d)
        .map(|_| if rng.random_bool(0.5) { size } else { -size })
        .collect()
}

/// The number `0 + ε_lane`.
fn unit(lane: usize) -> Lane {
    let mut e = [0.0; LANES];
    e[lane] = 1.0;
    Lane::with_partials(0.0, &e)
}

/// The backward sweep's buffers and accumulated parameter adjoints.
struct Sweep<'b, 'a, M, S> {
    problem: &'b Adjoint<'a, M, S>,
    lanes: Vec<Seed>,
    seeded: Seeded<'a, S>,
    p_lanes: Vec<Lane>,
    x: Vec<Lane>,
    dx: Vec<Lane>,
    /// Per lane, `(∂f/∂lane)ᵀ k̄` of the current stage.
    lane_values: Vec<f64>,
    /// `0 + ε_lane` for each lane of a chunk.
    units: Vec<Lane>,
    /// The adjoints of the inputs of the slots with weights.
    inputs_bar: Vec<f64>,
    /// The output adjoints of one slot.
    outputs_bar: Vec<f64>,
    /// Adjoint of the whole parameter vector (weights and the physical
    /// parameters asked for).
    p_bar: Vec<f64>,
    /// Right-hand-side evaluations of the sweep.
    evaluations: usize,
}

impl<M: Model, S: Slots> Sweep<'_, '_, M, S> {
    /// Runs backwards through the steps of `traj` (which must hold its
    /// dense output) from the adjoints of its saved states and final
    /// state; returns the adjoint of the initial state.
    fn run(
        &mut self,
        traj: &Trajectory<f64>,
        stops: &[f64],
        saved_bar: &[f64],
        final_bar: &[f64],
    ) -> Result<Vec<f64>, GradientError> {
        let n = traj.n_states();
        let dense = traj
            .dense()
            .expect("the adjoint's forward solve keeps its dense output");
        let bounds = dense.bounds();
        let times = traj.times();
        let is_stop = |t: f64| stops.binary_search_by(|s| s.total_cmp(&t)).is_ok();
        let mut y_bar = final_bar.to_vec();
        // Save points not yet swept, from the last backwards.
        let mut next_save = times.len();
        let mut k_bar = vec![0.0; STAGES * n];
        let mut stage_bar = vec![0.0; n];
        let mut arg = vec![0.0; n];
        // The adjoint of the current step's start.
        let mut y0_bar = vec![0.0; n];
        for step in (0..bounds.len() - 1).rev() {
            let (t, t_new) = (bounds[step], bounds[step + 1]);
            let h = t_new - t;
            let data = dense.step_data(step);
            let (y0, k) = data.split_at(n);
            k_bar.iter_mut().for_each(|v| *v = 0.0);
            y0_bar.iter_mut().for_each(|v| *v = 0.0);
            while next_save > 0 && times[next_save - 1] > t {
                next_save -= 1;
                let s_bar = &saved_bar[next_save * n..(next_save + 1) * n];
                let ts = times[next_save];
                if ts == t_new {
                    add(&mut y_bar, s_bar, 1.0);
                } else {
                    add(&mut y0_bar, s_bar, 1.0);
                    for (i, b) in dense_weights((ts - t) / h).iter().enumerate() {
                        add(&mut k_bar[i * n..(i + 1) * n], s_bar, h * b);
                    }
                }
            }
            if y_bar.iter().all(|&v| v == 0.0) && k_bar.iter().all(|&v| v == 0.0) {
                std::mem::swap(&mut y_bar, &mut y0_bar);
                continue;
            }
            let t_end = if is_stop(t_new) { below(t_new) } else { t_new };
            let t_first = if step > 0 && is_stop(t) { above(t) } else { t };
            let last = STAGES - 1;
            // The FSAL stage f(t_end, y_new), read by the interpolant only.
            if k_bar[last * n..].iter().any(|&v| v != 0.0) {
                combine(&mut arg, y0, k, &A[last], h);
                self.vjp(t_end, &arg, &k_bar[last * n..], &mut stage_bar)?;
                add(&mut y_bar, &stage_bar, 1.0);
            }
            // Stage s reads Y_s = y0 + h Σ_{j<s} A[s][j] k_j; the last
            // "stage argument" is y_new itself.
            for s in (1..STAGES).rev() {
                if s == last {
                    stage_bar.copy_from_slice(&y_bar);
                } else {
                    combine(&mut arg, y0, k, &A[s][..s], h);
                    let ts = if C[s] == 1.0 { t_end } else { t + C[s] * h };
                    self.vjp(ts, &arg, &k_bar[s * n..(s + 1) * n], &mut stage_bar)?;
                }
                add(&mut y0_bar, &stage_bar, 1.0);
                for j in 0..s {
                    add(&mut k_bar[j * n..(j + 1) * n], &stage_bar, h * A[s][j]);
                }
            }
            self.vjp(t_first, y0, &k_bar[..n], &mut stage_bar)?;
            add(&mut y0_bar, &stage_bar, 1.0);
            std::mem::swap(&mut y_bar, &mut y0_bar);
        }
        // Save points at the start.
        while next_save > 0 {
            next_save -= 1;
            add(
                &mut y_bar,
                &saved_bar[next_save * n..(next_save + 1) * n],
                1.0,
            );
        }
        Ok(y_bar)
    }

    /// `x̄ = (∂f/∂x)ᵀ k̄` at `(t, x)` into `x_bar`; adds `(∂f/∂p)ᵀ k̄` to
    /// the parameter adjoints.
    ///
    /// A slot with weights is evaluated in `f64` with its outputs seeded
    /// (`ȳ = (∂f/∂y)ᵀ k̄`) and its inputs' partials recorded (`∂v/∂lane`);
    /// its own VJP then gives `v̄` and `w̄`, and `v̄` reaches the states
    /// and parameters through the recorded partials:
    /// `∂f/∂x = F_x + F_y·N_v·v_x` without running the network in duals.
    fn vjp(
        &mut self,
        t: f64,
        x: &[f64],
        k_bar: &[f64],
        x_bar: &mut [f64],
    ) -> Result<(), GradientError> {
        let problem = self.problem;
        let n = x.len();
        for start in (0..self.lanes.len()).step_by(LANES) {
            let lanes = &self.lanes[start..self.lanes.len().min(start + LANES)];
            for (xi, &v) in self.x.iter_mut().zip(x) {
                *xi = Lane::constant(v);
            }
            for (lane, seed) in lanes.iter().enumerate() {
                match *seed {
                    Seed::State(i) => self.x[i].eps = self.units[lane].eps,
                    Seed::Param(i) => self.p_lanes[i].eps = self.units[lane].eps,
                    Seed::Output(_) => {}
                }
            }
            self.seeded.start_chunk(start, lanes.len());
            problem
                .model
                .derivatives(
                    Lane::from(t),
                    &self.x,
                    &self.p_lanes,
                    &self.seeded,
                    &mut self.dx,
                )
                .map_err(|source| SimError::Model { t, source })?;
            self.evaluations += 1;
            for (lane, seed) in lanes.iter().enumerate() {
                self.lane_values[start + lane] = self
                    .dx
                    .iter()
                    .zip(k_bar)
                    .map(|(d, &b)| d.partial(lane) * b)
                    .sum();
                if let Seed::Param(i) = *seed {
                    self.p_lanes[i] = Lane::constant(problem.p[i]);
                }
            }
        }
        if self.seeded.input_count > 0 {
            self.slot_vjps(n);
        }
        for (seed, &v) in self.lanes.iter().zip(&self.lane_values) {
            match *seed {
                Seed::State(i) => x_bar[i] = v,
                Seed::Param(i) => self.p_bar[i] += v,
                Seed::Output(_) => {}
            }
        }
        Ok(())
    }
}

impl<M: Model, S: Slots> Sweep<'_, '_, M, S> {
    /// The VJPs of the slots with weights, last evaluated first, and their
    /// input adjoints added to every lane through the recorded partials.
    /// A slot's output adjoint includes the paths through the slots
    /// evaluated after it that read its outputs (their inputs' partials on
    /// its output lanes).
    fn slot_vjps(&mut self, n: usize) {
        let problem = self.problem;
        let n_phys = M::PARAMETERS.len();
        let m = self.seeded.input_count;
        self.inputs_bar.iter_mut().for_each(|v| *v = 0.0);
        let inputs = self.seeded.inputs.borrow();
        let partials = self.seeded.partials.borrow();
        let through = |lane: usize, inputs_bar: &[f64]| -> f64 {
            partials[lane * m..(lane + 1) * m]
                .iter()
                .zip(inputs_bar)
                .map(|(d, b)| d * b)
                .sum()
        };
        let y_bar = &mut self.outputs_bar;
        for &s in self.seeded.order.borrow().iter().rev() {
            let (Some((input, output)), Some(shape)) =
                (self.seeded.offsets[s], problem.shapes.get(s))
            else {
                continue;
            };
            y_bar.clear();
            y_bar.extend((0..shape.outputs).map(|k| {
                let lane = n + output + k;
                self.lane_values[lane] + through(lane, &self.inputs_bar)
            }));
            problem.slots.vjp(
                s,
                &inputs[input..input + shape.inputs],
                &problem.p[n_phys..],
                y_bar,
                &mut self.inputs_bar[input..input + shape.inputs],
                &mut self.p_bar[n_phys..],
            );
        }
        for (lane, seed) in self.lanes.iter().enumerate() {
            if !matches!(seed, Seed::Output(_)) {
                self.lane_values[lane] += through(lane, &self.inputs_bar);
            }
        }
    }
}

/// `y + h Σⱼ a[j]·kⱼ` into `out` (`k` holds the stages one after another).
fn combine(out: &mut [f64], y: &[f64], k: &[f64], a: &[f64], h: f64) {
    let n = y.len();
    out.copy_from_slice(y);
    for (j, &aj) in a.iter().enumerate() {
        add(out, &k[j * n..(j + 1) * n], h * aj);
    }
}

/// `acc += c · v`.
fn add(acc: &mut [f64], v: &[f64], c: f64) {
    for (a, &x) in acc.iter_mut().zip(v) {
        *a += c * x;
    }
}

/// The slot set of the sweep's evaluations: slots without weights as the
/// user's set computes them; slots with weights in `f64`, their outputs
/// seeded on their lanes and their inputs recorded, values and partials.
struct Seeded<'s, S> {
    inner: &'s S,
    /// The weight tail of the parameter vector.
    weights: &'s [f64],
    /// Per slot, the offsets of its inputs and outputs among those of the
    /// slots with weights (`None` for a slot without weights).
    offsets: Vec<Option<(usize, usize)>>,
    /// Number of states: the first output lane follows the state lanes.
    n_states: usize,
    /// Inputs of all slots with weights.
    input_count: usize,
    /// The global lane of the chunk's first lane, and the chunk's width.
    chunk: Cell<(usize, usize)>,
    /// Values of the inputs of the slots with weights at the last evaluation.
    inputs: RefCell<Vec<f64>>,
    /// `∂input/∂lane`, one row of `input_count` per global lane.
    partials: RefCell<Vec<f64>>,
    /// Scratch for a slot's `f64` inputs and outputs.
    scratch: RefCell<(Vec<f64>, Vec<f64>)>,
    /// The slots with weights in the order of their evaluation.
    order: RefCell<Vec<usize>>,
}

impl<'s, S: Slots> Seeded<'s, S> {
    fn new(
        inner: &'s S,
        weights: &'s [f64],
        shapes: &[SlotShape],
        n_states: usize,
        lanes: usize,
    ) -> Self {
        let (mut inputs, mut outputs) = (0, 0);
        let offsets = shapes
            .iter()
            .map(|shape| {
                (shape.weights > 0).then(|| {
                    let at = (inputs, outputs);
                    inputs += shape.inputs;
                    outputs += shape.outputs;
                    at
                })
            })
            .collect();
        Seeded {
            inner,
            weights,
            offsets,
            n_states,
            input_count: inputs,
            chunk: Cell::new((0, 0)),
            inputs: RefCell::new(vec![0.0; inputs]),
            partials: RefCell::new(vec![0.0; inputs * lanes]),
            scratch: RefCell::new((Vec::new(), Vec::new())),
            order: RefCell::new(Vec::new()),
        }
    }

    /// Starts an evaluation whose lanes are the global lanes
    /// `start..start + width`.
    fn start_chunk(&self, start: usize, width: usize) {
        self.chunk.set((start, width));
        self.order.borrow_mut().clear();
    }
}

impl<S: Slots> Slots for Seeded<'_, S> {
    fn len(&self) -> Option<usize> {
        self.inner.len()
    }
    fn shape(&self, slot: usize) -> Option<SlotShape> {
        self.inner.shape(slot)
    }
    fn needs_physics(&self, slot: usize) -> bool {
        self.inner.needs_physics(slot)
    }
    fn eval<T: Scalar, W: Weights<T>>(
        &self,
        slot: usize,
        inputs: &[T],
        weights: W,
        outputs: &mut [T],
    ) {
        let Some((input_at, output_at)) = self.offsets.get(slot).copied().flatten() else {
            return self.inner.eval(slot, inputs, weights, outputs);
        };
        let (start, width) = self.chunk.get();
        let m = self.input_count;
        self.order.borrow_mut().push(slot);
        {
            let mut values = self.inputs.borrow_mut();
            let mut partials = self.partials.borrow_mut();
            for (j, v) in inputs.iter().enumerate() {
                values[input_at + j] = v.value();
                for lane in 0..width.min(T::PARTIALS) {
                    partials[(start + lane) * m + input_at + j] = v.partial(lane);
                }
            }
        }
        let mut scratch = self.scratch.borrow_mut();
        let (x, y) = &mut *scratch;
        x.clear();
        x.extend(inputs.iter().map(Scalar::value));
        y.clear();
        y.extend(outputs.iter().map(Scalar::value));
        self.inner.eval(slot, x, self.weights, y);
        let mut e = [0.0; LANES];
        for (k, (o, &v)) in outputs.iter_mut().zip(y.iter()).enumerate() {
            let added = T::constant(v - o.value());
            let lane = self.n_states + output_at + k;
            *o += if (start..start + width).contains(&lane) && lane - start < T::PARTIALS {
                e[lane - start] = 1.0;
                let seeded = T::with_partials(0.0, &e[..T::PARTIALS.min(LANES)]);
                e[lane - start] = 0.0;
                added + seeded
            } else {
                added
            };
        }
    }
    fn weight_count(&self) -> usize {
        self.inner.weight_count()
    }
    fn weight_names(&self, slot_names: &[&str]) -> Vec<String> {
        self.inner.weight_names(slot_names)
    }
    fn initial_weights(&self) -> Vec<f64> {
        self.inner.initial_weights()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ErrorNorm;
    use crate::sensitivity::gradient::gradient;
    use crate::test_models::{Chain, Forced, Kinked, Scaled, Switched};

    /// A loss that reads every state at every save point, nonlinearly and
    /// with weights that differ per point, and the final state.
    struct Everything(Vec<f64>);

    impl Loss for Everything {
        fn eval<T: Scalar>(&self, traj: &Trajectory<T>) -> Result<T, SimError> {
            let mut sum = T::zero();
            for k in 0..traj.len() {
                for (i, &x) in traj.saved(k).iter().enumerate() {
                    sum += x.sin() * ((k + 1) as f64) + x * x * (0.1 * i as f64);
                }
            }
            Ok(traj.final_state().iter().fold(sum, |s, &x| s + x * x * x))
        }
        fn checkpoints(&self) -> Option<Vec<f64>> {
            Some(self.0.clone())
        }
    }

    /// Adjoint and forward mode (steps chosen from the values, so both
    /// differentiate the same discretisation) agree to rounding.
    #[allow(clippy::too_many_arguments)]
    fn agree<M: Model + Sync>(
        model: &M,
        p: &[f64],
        init: &[Option<f64>],
        t1: f64,
        opts: Options,
        wrt: &Wrt,
        loss: &Everything,
    ) -> Gradient {
        let opts = opts.error_norm(ErrorNorm::ValuesOnly);
        let a = adjoint_gradient(model, &(), p, init, 0.0, t1, &opts, wrt, loss).unwrap();
        let f = gradient(model, &(), p, init, 0.0, t1, &opts, wrt, loss).unwrap();
        assert_eq!(a.directions, f.directions);
        assert!((a.value - f.value).abs() <= 1e-12 * f.value.abs());
        let scale = f.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 0.0);
        for (j, (ga, gf)) in a.gradient.iter().zip(&f.gradient).enumerate() {
            assert!(
                (ga - gf).abs() <= 1e-10 * scale,
                "direction {:?}: adjoint {ga}, forward {gf}",
                f.directions[j]
            );
        }
        a
    }

    #[test]
    fn agrees_with_forward_mode_on_every_parameter_and_initial_value() {
        // 11 states (two chunks of lanes), checkpoints at the start, inside
        // steps and at the end.
        let loss = Everything(vec![0.0, 0.3, 0.7, 1.2, 2.0]);
        let wrt = Wrt::all_params().and(Wrt::all_init());
        let g = agree(
            &Chain,
            &[0.7, 0.3, 1.1],
            &[None; 11],
            2.0,
            Options::default().rtol(1e-5),
            &wrt,
            &loss,
        );
        assert_eq!((g.gradient.len(), g.passes), (14, 1));
    }

    #[test]
    fn agrees_across_stops_and_time_events() {
        let loss = Everything(vec![0.25, 0.5, 0.9, 1.5]);
        let opts = Options::default().tstops(vec![0.25, 0.8]);
        agree(
            &Forced,
            &[0.7, 20.0],
            &[None],
            1.5,
            opts,
            &Wrt::all_params().and(Wrt::all_init()),
            &loss,
        );
        // Jumps of the right-hand side and of its Jacobian at 0.5, a time
        // event: the stages before it see the left side, those after the right.
        agree(
            &Kinked,
            &[],
            &[Some(0.2)],
            1.5,
            Options::default(),
            &Wrt::all_init(),
            &loss,
        );
        agree(
            &Switched,
            &[0.9],
            &[None],
            1.5,
            Options::default(),
            &Wrt::all_params().and(Wrt::all_init()),
            &loss,
        );
    }

    #[test]
    fn agrees_with_fixed_steps_and_through_init_expressions() {
        let loss = Everything(vec![0.35, 1.0]);
        let fixed = Options::default().adaptive(false).initial_step(0.1);
        agree(
            &Chain,
            &[0.7, 0.3, 1.1],
            &[None; 11],
            1.0,
            fixed,
            &Wrt::all_params(),
            &loss,
        );
        // x(0) = b·a: the gradient with respect to a and b runs through the init.
        let g = agree(
            &Scaled,
            &[0.8, 1.5],
            &[None],
            1.0,
            Options::default(),
            &Wrt::all_params(),
            &loss,
        );
        assert!(g.gradient[1] != 0.0);
        // A given initial value cuts that path: then ∂/∂b is zero.
        let given = Options::default();
        let a = adjoint_gradient(
            &Scaled,
            &(),
            &[0.8, 1.5],
            &[Some(2.0)],
            0.0,
            1.0,
            &given,
            &Wrt::all_params(),
            &loss,
        )
        .unwrap();
        assert_eq!(a.gradient[1], 0.0);
    }

    #[test]
    fn other_solvers_are_refused_by_name() {
        let loss = Everything(vec![1.0]);
        let opts = Options::default().solver(Solver::Rodas4);
        let err = adjoint_gradient(
            &Forced,
            &(),
            &[0.7, 20.0],
            &[None],
            0.0,
            1.0,
            &opts,
            &Wrt::all_params(),
            &loss,
        )
        .unwrap_err();
        assert!(err.to_string().contains("Tsit5"), "{err}");
    }
}
