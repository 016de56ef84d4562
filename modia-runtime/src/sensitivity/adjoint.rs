//! Gradients of losses by the discrete adjoint: one forward solve that
//! tapes its steps, one sweep backward through them, for every solver
//! (Tsit5 adaptive or fixed-step, RK4, Rodas4).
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
//! # What is differentiated, and which steps
//!
//! The exact derivative of the solution with the steps the taped forward
//! solve took (the step sizes held fixed, as in every discrete adjoint).
//! [`Gradient::value`] is always the loss of the `f64` solve at the
//! requested options, the value the primal solve gives.
//!
//! * With [`crate::ErrorNorm::ValuesOnly`], and for Rodas4 always, the
//!   taped solve *is* that `f64` solve: the steps are chosen for the
//!   values, and the gradient is the one forward mode computes with the
//!   values-only norm, to rounding. (Rodas4 is L-stable: on the steps of
//!   the values the sensitivities are integrated stably too, and a taped
//!   dual solve would cost Rodas4's fourteen extra dual evaluations per
//!   step.)
//! * With the default [`crate::ErrorNorm::WithPartials`] and an explicit
//!   method, steps chosen for
//!   the values alone can leave the sensitivities unstable (on the
//!   grey-box vehicle at rtol 1e-3 the gradient is then off by a factor of
//!   10¹⁰). So the taped solve runs in `Dual64`, seeded along one fixed
//!   pseudo-random combination of the requested directions, and its
//!   step-size control measures that directional derivative too: a random
//!   direction excites every sensitivity the gradient needs. Its values
//!   (the tape holds the real parts) are a solve on slightly different
//!   steps than the primal's, so the value is taken from a separate `f64`
//!   solve at the same options: one primal solve more, about a fifth of the
//!   forward work, for a value that is the same for every method
//!   (forward mode reports its first pass's). Forward mode's passes take
//!   their own steps, so the two gradients agree to the tolerance.
//!
//! # How
//!
//! The loss is differentiated with respect to the saved states and the
//! final state (forward mode over the loss alone); then the sweep
//! ([`crate::solvers`]' reverse module) runs through the steps backwards, each
//! method's reverse step pulling the adjoint of a step's end back to its
//! start: for an explicit tableau through its stages, for Rodas4 through
//! transposed solves with the taped LU factors of `W` and the exact second
//! derivatives of `f` that `W` and `f_t` bring in. Every stage's
//! vector–Jacobian product is one call of [`Model::derivatives_vjp`]
//! (generated reverse-mode code for `model!` models; slots with weights by
//! [`crate::Slot::vjp`] there), with the stage times of the forward solve
//! (just below a stop for the stages that end on it, just above it for the
//! first stage after it).
//!
//! # Memory
//!
//! By default the tape of every step is kept: `(1 + s)·n` numbers per step
//! for an explicit method of `s` stages (8n for Tsit5, 6n for RK4),
//! `8n + n²` for Rodas4, and four times per step. For long horizons
//! [`crate::Options::adjoint_stored_steps`]`(k)` keeps the state every `k`
//! steps instead and recomputes the tapes of `k` steps at a time in the
//! sweep: memory `⌈steps/k⌉·n + k·tape`, at the cost of retaking every
//! step once (about one more forward solve); the gradient is the same to
//! rounding (the recomputed steps are the forward's to the bit). With
//! `k ≈ √steps` both parts are `O(√steps)`.

use super::forward::Passes;
use super::gradient::{
    Direction, Gradient, GradientError, Loss, Wrt, check_init, finished, loss_options, prepare,
    underflow_in,
};
use super::observed::{attach, pull_back, real_values};
use crate::autodiff::{LANES, Lane, unit};
use crate::solvers::reverse::{Recording, record};
use crate::trajectory::Trajectory;
use crate::{ErrorNorm, Model, Options, Scalar, SimError, Slots, Solver, solve};
use num_dual::Dual64;
use rand::{RngExt, SeedableRng};

/// The value and gradient of `loss` of the solve of `model` from `t0` to
/// `t1` with respect to `wrt`, by the discrete adjoint of the options'
/// solver.
///
/// The problem's solves (`passes`) with `opts`, as forward mode takes them. The loss sees the states
/// at its checkpoints (or the options' save points) and the final state;
/// its trajectory has no dense output. [`Gradient::passes`] counts the
/// forward solves (2 with [`ErrorNorm::WithPartials`] and an explicit
/// method: the primal for the value and the taped one; 1 otherwise), and
/// [`Gradient::stats`] adds the sweep's right-hand sides to their work; see
/// the [module docs](self) for what is differentiated.
pub(crate) fn adjoint_gradient<M: Model + Sync, S: Slots + Sync, L: Loss>(
    passes: &Passes<'_, M, S>,
    opts: &Options,
    wrt: &Wrt,
    loss: &L,
) -> Result<Gradient, GradientError> {
    let Passes {
        model,
        slots,
        p,
        init,
        t0,
        t1,
    } = *passes;
    let dirs = prepare::<M>(p, wrt)?;
    check_init::<M>(init)?;
    let o = loss_options::<M, L>(opts, loss, t0, t1)?;
    let problem = Adjoint {
        model,
        slots,
        p,
        init,
        t0,
        dirs: &dirs,
    };
    // Rodas4 is L-stable: on the steps of the values it integrates the
    // sensitivities stably too, so its taped solve is the primal one.
    let probe = o.error_norm == ErrorNorm::WithPartials && o.solver != Solver::Rodas4;
    let observed = loss.observed();
    let (value, gradient, pass_stats, sweep) = if !probe {
        let rec = problem.record::<f64>(&[], t0, t1, &o)?;
        let traj = real_values(model, slots, p, rec.trajectory(), &observed)?;
        let value = loss.eval(&traj)?;
        let (g, sweep) = problem.sweep(&rec, &traj, loss)?;
        (value, g, vec![rec.trajectory().stats()], sweep)
    } else {
        // The primal, whose loss is the value, beside the taped pass.
        let x0 = problem.initial_state::<f64>(&[])?;
        let mut primal = None;
        let taped = rayon::in_place_scope(|scope| {
            scope.spawn(|_| {
                primal = Some(
                    solve(model, slots, p, &x0, t0, t1, &o).and_then(|mut traj| {
                        attach(model, slots, p, &mut traj, &observed)?;
                        Ok(traj)
                    }),
                )
            });
            let rec = problem
                .record::<Dual64>(&probe_direction(dirs.len()), t0, t1, &o)
                .map_err(|e| {
                    let pass = format!(
                        "the adjoint's taped forward pass (Dual64, its steps controlled along a \
                             random combination of the {} directions)",
                        dirs.len()
                    );
                    underflow_in(e, &pass, |_| "that combination".into())
                })?;
            let (g, sweep) = problem.sweep(
                &rec,
                &real_values(model, slots, p, rec.trajectory(), &observed)?,
                loss,
            )?;
            Ok::<_, GradientError>((rec, g, sweep))
        });
        let primal = primal.expect("the scope ran the primal")?;
        let (rec, g, sweep) = taped?;
        let value = loss.eval(&primal)?;
        let stats = vec![primal.stats(), rec.trajectory().stats()];
        (value, g, stats, sweep)
    };
    let mut stats = pass_stats
        .iter()
        .fold(crate::Stats::default(), |a, &b| a + b);
    stats.derivative_evaluations += sweep;
    finished::<M>(Gradient {
        value,
        gradient,
        directions: dirs,
        method: super::Method::Adjoint,
        passes: pass_stats.len(),
        value_spread: 0.0,
        stats,
        pass_stats,
    })
}

/// The adjoints of a loss: `∂loss/∂x` at every saved point (`len·n`
/// entries, save point after save point), at the final state, and of the
/// attached observed variables (`len·m`).
struct StateAdjoints {
    saved: Vec<f64>,
    last: Vec<f64>,
    observed: Vec<f64>,
}

/// The adjoints of `loss` at `traj` (forward mode over the loss alone).
fn state_adjoints<L: Loss>(loss: &L, traj: &Trajectory<f64>) -> Result<StateAdjoints, SimError> {
    let n = traj.n_states();
    let saved = traj.states();
    let observed = traj.observed_variables().to_vec();
    let mut y = Vec::with_capacity(traj.len() * observed.len());
    for k in 0..traj.len() {
        y.extend_from_slice(traj.observed(k));
    }
    let (len_x, len_y) = (saved.len(), y.len());
    let total = len_x + n + len_y;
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
    seeded.attach_observed(observed, constant(&y));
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
    let observed = bar.split_off(len_x + n);
    let last = bar.split_off(len_x);
    Ok(StateAdjoints {
        saved: bar,
        last,
        observed,
    })
}

/// Entry `k` of the saved states of `traj`, then of its final state, then
/// of its observed variables.
fn entry(traj: &mut Trajectory<Lane>, k: usize) -> &mut Lane {
    let (len, n) = (traj.states().len(), traj.n_states());
    if k >= len + n {
        return &mut traj.observed_mut()[k - len - n];
    }
    let (saved, last) = traj.states_mut();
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
    init: &'a [Option<f64>],
    t0: f64,
    dirs: &'a [Direction],
}

impl<M: Model, S: Slots> Adjoint<'_, M, S> {
    /// The parameters in `T`, each direction asked for moved by `probe[j]`
    /// along the single derivative part (empty `probe`: none).
    fn parameters<T: Scalar>(&self, probe: &[f64]) -> Vec<T> {
        let mut p: Vec<T> = self.p.iter().map(|&v| T::constant(v)).collect();
        for (d, &r) in self.dirs.iter().zip(probe) {
            if let Direction::Param(i) = *d {
                p[i] += T::with_partials(0.0, &[r]);
            }
        }
        p
    }

    /// The initial state in `T` from the parameters moved along `probe`,
    /// the given initial values, and the initial values asked for moved
    /// along `probe`; checked against the model's other `init` values.
    fn initial_state<T: Scalar>(&self, probe: &[f64]) -> Result<Vec<T>, SimError> {
        let p = self.parameters::<T>(probe);
        let x0 = self.start(&p, |j| probe.get(j).map(|&r| T::with_partials(0.0, &[r])))?;
        let x0_values: Vec<f64> = x0.iter().map(Scalar::value).collect();
        self.model
            .check_initial(self.t0, &x0_values, self.p, self.slots)
            .map_err(|source| SimError::Model { t: self.t0, source })?;
        Ok(x0)
    }

    /// The initial state in `T` at the parameters `p`: the `init` values,
    /// the given initial values, `seed(j)` added to the initial value that
    /// direction `j` asks for (the directions of `seed`'s chunk only), and
    /// the states that the initial equations determine solved for.
    fn start<T: Scalar>(
        &self,
        p: &[T],
        seed: impl Fn(usize) -> Option<T>,
    ) -> Result<Vec<T>, SimError> {
        let mut x0 = vec![T::zero(); M::STATES.len()];
        self.model.initial_state(p, &mut x0);
        for (x, given) in x0.iter_mut().zip(self.init) {
            if let Some(v) = given {
                *x = T::constant(*v);
            }
        }
        for (j, d) in self.dirs.iter().enumerate() {
            if let (Direction::Init(i), Some(s)) = (*d, seed(j)) {
                x0[i] += s;
            }
        }
        crate::initial::solve_initial(self.model, self.t0, p, self.slots, &mut x0)
            .map_err(|source| SimError::Model { t: self.t0, source })?;
        Ok(x0)
    }

    /// The taped forward solve in `T`, seeded along `probe`.
    fn record<T: Scalar>(
        &self,
        probe: &[f64],
        t0: f64,
        t1: f64,
        opts: &Options,
    ) -> Result<Recording<T>, SimError> {
        let x0 = self.initial_state::<T>(probe)?;
        let p = self.parameters::<T>(probe);
        record(self.model, self.slots, &p, &x0, t0, t1, opts)
    }

    /// The gradient from the backward sweep through `rec`, whose `f64`
    /// values (with the loss's observed variables attached) are `traj`,
    /// and the sweep's right-hand-side evaluations.
    fn sweep<T: Scalar, L: Loss>(
        &self,
        rec: &Recording<T>,
        traj: &Trajectory<f64>,
        loss: &L,
    ) -> Result<(Vec<f64>, usize), GradientError> {
        let mut bars = state_adjoints(loss, traj)?;
        let mut p_direct = vec![0.0; self.p.len()];
        pull_back(
            self.model,
            self.slots,
            self.p,
            traj,
            &bars.observed,
            &mut bars.saved,
            &mut p_direct,
        )?;
        let adj = rec.sweep(self.model, self.slots, self.p, &bars.saved, &bars.last)?;
        let mut grad = self.initial_state_part(&adj.x0_bar)?;
        for (g, d) in grad.iter_mut().zip(self.dirs) {
            if let Direction::Param(i) = *d {
                *g += adj.p_bar[i] + p_direct[i];
            }
        }
        Ok((grad, adj.evaluations))
    }

    /// The gradient's part through the initial state, `(∂x₀/∂d)ᵀ x̄₀` for
    /// each direction `d`: `x̄₀` itself for an initial value asked for (and
    /// what the initial equations make of it), through the `init`
    /// expressions and the initial equations for a parameter.
    fn initial_state_part(&self, x0_bar: &[f64]) -> Result<Vec<f64>, SimError> {
        let mut grad = vec![0.0; self.dirs.len()];
        let directions: Vec<usize> = (0..self.dirs.len()).collect();
        for chunk in directions.chunks(LANES) {
            let mut pt: Vec<Lane> = self.p.iter().map(|&v| Lane::constant(v)).collect();
            for (lane, &j) in chunk.iter().enumerate() {
                if let Direction::Param(i) = self.dirs[j] {
                    pt[i] += unit(lane);
                }
            }
            let lane = |j: usize| chunk.iter().position(|&c| c == j).map(unit);
            let x0 = self.start(&pt, lane)?;
            for (lane, &j) in chunk.iter().enumerate() {
                grad[j] = x0
                    .iter()
                    .zip(x0_bar)
                    .map(|(x, b)| x.partial(lane) * b)
                    .sum();
            }
        }
        Ok(grad)
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensitivity::gradient::gradient;
    use crate::test_models::{Chain, Forced, Kinked, Scaled, Switched};
    use crate::{ErrorNorm, Solver};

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
        agree_with(model, &(), p, init, t1, opts, wrt, loss)
    }

    /// [`agree`] with slots; with fixed steps (RK4, or `adaptive(false)`)
    /// also against central differences of `f64` solves on the same
    /// grid, to 1e-6 of the gradient's largest entry.
    #[allow(clippy::too_many_arguments)]
    fn agree_with<M: Model + Sync, S: Slots + Sync>(
        model: &M,
        slots: &S,
        p: &[f64],
        init: &[Option<f64>],
        t1: f64,
        opts: Options,
        wrt: &Wrt,
        loss: &Everything,
    ) -> Gradient {
        let opts = opts.error_norm(ErrorNorm::ValuesOnly);
        let passes = Passes {
            model,
            slots,
            p,
            init,
            t0: 0.0,
            t1,
        };
        let a = adjoint_gradient(&passes, &opts, wrt, loss).unwrap();
        let f = gradient(model, slots, p, init, 0.0, t1, &opts, wrt, loss).unwrap();
        assert_eq!(a.directions, f.directions);
        assert!((a.value - f.value).abs() <= 1e-12 * f.value.abs());
        let scale = f.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(scale > 0.0);
        for (j, (ga, gf)) in a.gradient.iter().zip(&f.gradient).enumerate() {
            assert!(
                (ga - gf).abs() <= 1e-10 * scale,
                "{:?}, direction {:?}: adjoint {ga}, forward {gf}",
                opts.solver,
                f.directions[j]
            );
        }
        let fixed = !opts.adaptive || matches!(opts.solver, Solver::Rk4 { .. });
        if fixed {
            let value = |p: &[f64], init: &[Option<f64>]| {
                gradient(model, slots, p, init, 0.0, t1, &opts, &Wrt::default(), loss)
                    .unwrap()
                    .value
            };
            let mut x0 = vec![0.0; M::STATES.len()];
            model.initial_state(p, &mut x0);
            for (j, d) in a.directions.iter().enumerate() {
                let (mut pp, mut pm) = (p.to_vec(), p.to_vec());
                let (mut ip, mut im) = (init.to_vec(), init.to_vec());
                let delta = match *d {
                    Direction::Param(i) => {
                        let h = if p[i] == 0.0 { 1e-5 } else { 1e-5 * p[i].abs() };
                        pp[i] += h;
                        pm[i] -= h;
                        h
                    }
                    Direction::Init(i) => {
                        let v = init[i].unwrap_or(x0[i]);
                        let h = if v == 0.0 { 1e-5 } else { 1e-5 * v.abs() };
                        ip[i] = Some(v + h);
                        im[i] = Some(v - h);
                        h
                    }
                };
                let fd = (value(&pp, &ip) - value(&pm, &im)) / (2.0 * delta);
                assert!(
                    (a.gradient[j] - fd).abs() <= 1e-6 * scale,
                    "{:?}, direction {d:?}: adjoint {}, central differences {fd}",
                    opts.solver,
                    a.gradient[j]
                );
            }
        }
        a
    }

    /// The solvers every model goes through: Tsit5 adaptive and on a fixed
    /// grid, RK4, Rodas4 adaptive and on a fixed grid.
    fn every_solver(dt: f64) -> Vec<Options> {
        let o = Options::default().rtol(1e-6).atol(1e-9);
        vec![
            o.clone(),
            o.clone().adaptive(false).initial_step(dt),
            o.clone().solver(Solver::Rk4 { dt }),
            o.clone().solver(Solver::Rodas4),
            o.solver(Solver::Rodas4).adaptive(false).initial_step(dt),
        ]
    }

    #[test]
    fn every_solver_on_the_chain_model() {
        let loss = Everything(vec![0.0, 0.3, 0.7, 1.0]);
        let wrt = Wrt::all_params().and(Wrt::init(&["x0", "x5"]));
        for opts in every_solver(0.05) {
            agree(
                &Chain,
                &[0.7, 0.3, 1.1],
                &[None; 11],
                1.0,
                opts,
                &wrt,
                &loss,
            );
        }
    }

    #[test]
    fn every_solver_across_time_events() {
        // The Jacobian jumps at t = 0.5 and t = 1 (time events), tstops at
        // 0.25 and 0.8; checkpoints inside steps and on the stops.
        let loss = Everything(vec![0.25, 0.4, 0.5, 0.9, 1.5]);
        let wrt = Wrt::all_params().and(Wrt::all_init());
        for opts in every_solver(0.07) {
            let opts = opts.tstops(vec![0.25, 0.8]);
            agree(&Switched, &[0.9], &[None], 1.5, opts, &wrt, &loss);
        }
    }

    #[test]
    fn every_solver_through_a_torn_nonlinear_loop() {
        let loss = Everything(vec![0.05, 0.12, 0.2]);
        let wrt = Wrt::params(&["A", "R", "C", "Vt"]);
        let p = [5.0, std::f64::consts::TAU, 100.0, 1e-3, 1e-12, 0.025];
        for opts in every_solver(2e-3) {
            agree(
                &crate::test_models::Diode,
                &p,
                &[None],
                0.2,
                opts,
                &wrt,
                &loss,
            );
        }
    }

    #[test]
    fn every_solver_on_the_index_reduced_cartesian_pendulum() {
        use crate::test_models::CartesianPendulum;
        let loss = Everything(vec![0.3, 0.6, 1.0]);
        let wrt = Wrt::params(&["L", "g", "theta0"]).and(Wrt::init(&["vx"]));
        let p = [1.0, 1.0, 9.81, 0.5];
        let init = vec![None; CartesianPendulum::STATES.len()];
        for opts in every_solver(0.02).into_iter().rev() {
            agree(&CartesianPendulum, &p, &init, 1.0, opts, &wrt, &loss);
        }
    }

    #[test]
    fn every_solver_through_a_network_slot_with_weights() {
        use crate::ann::{Activation, Mlp};
        use crate::test_models::Decay;
        let net = Mlp::new(&[1, 6, 1], &[Activation::Tanh, Activation::Identity])
            .unwrap()
            .with_seed(3);
        let sim = crate::Simulation::with_slots(Decay, (net,)).unwrap();
        let p = sim.parameters();
        let wrt = Wrt::param_range(sim.slot_weights("rate").unwrap())
            .and(Wrt::params(&["k"]))
            .and(Wrt::all_init());
        let loss = Everything(vec![0.5, 1.2, 2.0]);
        for opts in every_solver(0.05) {
            let g = agree_with(&Decay, sim.slots(), &p, &[None], 2.0, opts, &wrt, &loss);
            assert_eq!(g.gradient.len(), p.len() + 1);
        }
    }

    #[test]
    fn rodas4_on_robertson_with_respect_to_the_rate_constants() {
        use crate::test_models::Robertson;
        let loss = Everything(vec![0.1, 0.5, 1.0]);
        let p = [0.04, 3e7, 1e4];
        let adaptive = Options::default()
            .solver(Solver::Rodas4)
            .rtol(1e-6)
            .atol(1e-10);
        agree(
            &Robertson,
            &p,
            &[None; 3],
            1.0,
            adaptive,
            &Wrt::all_params(),
            &loss,
        );
        let fixed = Options::default()
            .solver(Solver::Rodas4)
            .adaptive(false)
            .initial_step(2e-3);
        agree(
            &Robertson,
            &p,
            &[None; 3],
            1.0,
            fixed,
            &Wrt::all_params(),
            &loss,
        );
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
        let passes = Passes {
            model: &Scaled,
            slots: &(),
            p: &[0.8, 1.5],
            init: &[Some(2.0)],
            t0: 0.0,
            t1: 1.0,
        };
        let a = adjoint_gradient(&passes, &given, &Wrt::all_params(), &loss).unwrap();
        assert_eq!(a.gradient[1], 0.0);
    }

    /// `x' = −x + a·sin(w·t)` at `a = 0` with `w = 1e17`: the value decays
    /// smoothly, but its sensitivity to `a` integrates `sin(w·t)`, which
    /// rounding makes noise at that frequency; with a tiny atol no step is
    /// small enough for it. Both the forward-mode pass and the adjoint's
    /// taped pass say so and what to try, and the values-only norm works.
    #[test]
    fn a_sensitivity_that_underflows_the_step_size_is_named_with_advice() {
        let loss = Everything(vec![0.5, 1.0]);
        let p = [0.0, 1e17];
        let opts = Options::default().rtol(1e-6).atol(1e-16);
        let wrt = Wrt::params(&["a"]);
        let forward = gradient(&Forced, &(), &p, &[None], 0.0, 1.0, &opts, &wrt, &loss);
        let passes = Passes {
            model: &Forced,
            slots: &(),
            p: &p,
            init: &[None],
            t0: 0.0,
            t1: 1.0,
        };
        let adjoint = adjoint_gradient(&passes, &opts, &wrt, &loss);
        for (e, pass) in [
            (
                forward.unwrap_err(),
                "the forward-mode pass of 1 direction(s) from parameter `a`",
            ),
            (adjoint.unwrap_err(), "the adjoint's taped forward pass"),
        ] {
            match &e {
                GradientError::SensitivityStepUnderflow {
                    pass: p,
                    direction,
                    t,
                    h,
                } => {
                    assert!(p.starts_with(pass), "{p}");
                    assert!(*t < 1.0 && *h < 1e-14, "t = {t}, h = {h:e}");
                    if pass.starts_with("the forward") {
                        assert_eq!(direction, "parameter `a`");
                    }
                }
                other => panic!("expected SensitivityStepUnderflow, got {other:?}"),
            }
            let m = e.to_string();
            for advice in [
                "ErrorNorm::ValuesOnly",
                "Method::Adjoint",
                "atol",
                "dominated by the sensitivity",
            ] {
                assert!(m.contains(advice), "`{advice}` missing from: {m}");
            }
        }
        let values = opts.error_norm(ErrorNorm::ValuesOnly);
        let g = gradient(&Forced, &(), &p, &[None], 0.0, 1.0, &values, &wrt, &loss).unwrap();
        assert!(g.value.is_finite() && g.gradient[0].is_finite());
    }
}
