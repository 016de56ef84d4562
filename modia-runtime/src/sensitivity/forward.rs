//! Forward mode through the solvers: the passes behind
//! [`Method::Forward`](super::Method::Forward) and
//! [`SensitivityProblem::trajectory_sensitivities`](super::SensitivityProblem::trajectory_sensitivities).
//!
//! Each pass runs the whole simulation in `DualSVec64<N>` numbers with `N`
//! seeded directions (a parameter seeded as `T::with_partials(p_i, e_j)`,
//! the others `T::constant`), so a gradient of `d` directions takes
//! `⌈d / N⌉` passes; one direction runs in `Dual64`. The passes are
//! independent and run in parallel on rayon's global thread pool
//! (`RAYON_NUM_THREADS` sets its size) beside one `f64` solve, the primal,
//! which is why the model and the slots must be `Sync`.
//! The initial state is computed by [`Model::initial_state`] in the dual type,
//! so `init` expressions that depend on seeded parameters carry their
//! derivatives; a state whose initial value is itself seeded starts at
//! `x0_i + ε_j`.
//!
//! # The value is the primal's
//!
//! The step-size control measures the derivative parts too
//! ([`crate::ErrorNorm::WithPartials`]), so every pass takes its own steps
//! and its values agree with the `f64` solve at the same options only to
//! the solver tolerance (on the grey-box vehicle at rtol 1e-3: 0.332 from
//! the first pass against 0.385 from the `f64` solve). So the reported
//! [`Gradient::value`] (and the states of [`TrajectorySensitivities`]) come
//! from the `f64` solve, run beside the passes: exactly what simulating at
//! the options gives. [`Gradient::value_spread`] is the largest difference
//! of a pass's loss from it, so that the inconsistency can be seen (of the
//! order of the tolerance; rounding for fixed steps or
//! [`crate::ErrorNorm::ValuesOnly`]).
//!
//! # Growth of sensitivities
//!
//! Non-finite partials already fail the solve ([`SimError::NonFinite`]). On
//! top of that, every saved point is checked: a partial beyond
//! [`GROWTH_BOUND`]` · (1 + |value|)` is reported as
//! [`GradientError::SensitivityGrowth`] with the time, the state and the
//! direction, since such a sensitivity is almost always an unstable
//! discretisation of the sensitivity equations rather than a real one.

use super::Method;
use super::gradient::{
    Gradient, GradientError, TrajectorySensitivities, check_init, finished, loss_options, prepare,
    underflow_in,
};
use super::loss::Loss;
use super::observed::attach;
use super::wrt::{Direction, Wrt, describe};
use crate::error::RequestError;
use crate::trajectory::{Stats, Trajectory};
use crate::{Model, Options, SaveAt, Scalar, SimError, Slots, solve};
use nalgebra::DMatrix;
use num_dual::{Dual64, DualSVec64};
use rayon::prelude::*;

/// The number of directions per forward-mode pass for `directions`
/// directions: 8 or 16, whichever the cost model
/// `⌈passes / threads⌉ · (15 + N)` (rayon's threads, passes in parallel)
/// makes cheaper, 8 on a tie.
///
/// The model's constants come from the `grey_box` bench of `gbm-vehicle`
/// (232 network weights, 2 threads, built for x86-64-v3): 31.8 ms at
/// N = 8 (29 passes) and 23.0 ms at N = 16 (15 passes) put the cost of a
/// pass at about `a + b·N` with `a ≈ 15 b`, the part every pass pays
/// whatever its width (the values, the solver). Wider chunks measured
/// worse than the model says (N = 24: 24.7 ms, N = 32: 25.6 ms), as the
/// duals no longer fit the registers. With few directions N = 8 wins
/// because every pass takes the steps its most demanding direction needs:
/// for the vehicle's 10 physical parameters, 2 passes of 8 run side by
/// side in the time of one.
pub(crate) fn chunk_width(directions: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    let cost = |n: usize| pass_rounds(directions, n, threads) * (15 + n);
    if cost(16) < cost(8) { 16 } else { 8 }
}

/// Rounds of parallel passes for `directions` in chunks of `width` on
/// `threads` threads.
pub(crate) fn pass_rounds(directions: usize, width: usize, threads: usize) -> usize {
    directions.div_ceil(width).div_ceil(threads.max(1))
}

/// A partial `∂x_i/∂θ_j` at a saved point beyond `GROWTH_BOUND · (1 + |x_i|)`
/// is flagged as [`GradientError::SensitivityGrowth`].
pub const GROWTH_BOUND: f64 = 1e12;

/// What every pass solves: the model with its slots at parameters `p` from
/// initial values `init` (one per state, `None` for the model's `init`)
/// over `[t0, t1]`.
pub(crate) struct Passes<'a, M, S> {
    pub(crate) model: &'a M,
    pub(crate) slots: &'a S,
    pub(crate) p: &'a [f64],
    pub(crate) init: &'a [Option<f64>],
    pub(crate) t0: f64,
    pub(crate) t1: f64,
}

impl<M: Model, S: Slots> Passes<'_, M, S> {
    /// Runs one pass in `T` with `dirs` (at most `T::PARTIALS`) seeded;
    /// no direction in `f64` is the primal solve. The model's variables
    /// `observed` are attached at the save points (for the loss).
    fn pass<T: Scalar>(
        &self,
        opts: &Options,
        dirs: &[Direction],
        observed: &[usize],
    ) -> Result<Trajectory<T>, GradientError> {
        let Passes {
            model,
            slots,
            p,
            init,
            t0,
            t1,
        } = *self;
        let n = M::STATES.len();
        check_init::<M>(init)?;
        let mut seed = vec![0.0; dirs.len()];
        let mut seeded = |j: usize, v: f64| {
            seed.iter_mut().for_each(|s| *s = 0.0);
            seed[j] = 1.0;
            T::with_partials(v, &seed)
        };
        let mut pt: Vec<T> = p.iter().map(|&v| T::constant(v)).collect();
        for (j, d) in dirs.iter().enumerate() {
            if let Direction::Param(i) = *d {
                pt[i] = seeded(j, p[i]);
            }
        }
        let mut x0 = vec![T::zero(); n];
        model.initial_state(&pt, &mut x0);
        for (x, given) in x0.iter_mut().zip(init) {
            if let Some(v) = given {
                *x = T::constant(*v);
            }
        }
        for (j, d) in dirs.iter().enumerate() {
            if let Direction::Init(i) = *d {
                x0[i] = seeded(j, x0[i].value());
            }
        }
        crate::initial::solve_initial(model, t0, &pt, slots, &mut x0)
            .map_err(|source| SimError::Model { t: t0, source })?;
        let x0_values: Vec<f64> = x0.iter().map(|x| x.value()).collect();
        model
            .check_initial(t0, &x0_values, p, slots)
            .map_err(|source| SimError::Model { t: t0, source })?;
        let mut traj = solve(model, slots, &pt, &x0, t0, t1, opts).map_err(|e| {
            let pass = match dirs.first() {
                Some(&d) => format!(
                    "the forward-mode pass of {} direction(s) from {}",
                    dirs.len(),
                    describe::<M>(d)
                ),
                None => "the solve".into(),
            };
            underflow_in(e, &pass, |j| describe::<M>(dirs[j]))
        })?;
        check_growth::<M, T>(&traj, dirs)?;
        attach(model, slots, &pt, &mut traj, observed)?;
        Ok(traj)
    }

    /// The primal `f64` solve and one pass in `T` per chunk of `width`
    /// directions, all in parallel on rayon's thread pool, each with the
    /// variables `observed` attached. The primal's error comes first, then
    /// the first failing pass in chunk order.
    fn with_primal<T: Scalar>(
        &self,
        opts: &Options,
        dirs: &[Direction],
        width: usize,
        observed: &[usize],
    ) -> Result<(Trajectory<f64>, Vec<Trajectory<T>>), GradientError>
    where
        M: Sync,
        S: Sync,
    {
        let (primal, passes) = rayon::join(
            || self.pass::<f64>(opts, &[], observed),
            || -> Vec<_> {
                dirs.par_chunks(width)
                    .map(|chunk| self.pass::<T>(opts, chunk, observed))
                    .collect()
            },
        );
        Ok((primal?, passes.into_iter().collect::<Result<_, _>>()?))
    }
}

/// The growth check on the saved points and the final state.
fn check_growth<M: Model, T: Scalar>(
    traj: &Trajectory<T>,
    dirs: &[Direction],
) -> Result<(), GradientError> {
    let n = traj.n_states();
    let rows = (0..traj.len())
        .map(|k| (traj.times()[k], traj.saved(k)))
        .chain(std::iter::once((traj.final_time(), traj.final_state())));
    for (t, x) in rows {
        for (i, xi) in x.iter().enumerate().take(n) {
            let bound = GROWTH_BOUND * (1.0 + xi.value().abs());
            for (j, &d) in dirs.iter().enumerate() {
                let dj = xi.partial(j);
                if dj.abs() > bound || dj.is_nan() {
                    return Err(GradientError::SensitivityGrowth {
                        t,
                        state: M::STATES[i],
                        direction: describe::<M>(d),
                        partial: dj,
                        value: xi.value(),
                    });
                }
            }
        }
    }
    Ok(())
}

fn sum_stats(all: &[Stats]) -> Stats {
    all.iter().fold(Stats::default(), |total, s| total + *s)
}

/// The value and gradient of `loss` of the solve of `model` from `t0` to
/// `t1`, with respect to `wrt`, by forward mode with [`chunk_width`]
/// directions per pass (one direction in `Dual64`).
///
/// * `p`: the flat parameter vector (resolved, e.g. [`crate::Simulation::parameters`]).
/// * `init`: one entry per state: `None` takes the model's `init`
///   expression (differentiated through the parameters), `Some(v)` fixes
///   the initial value (as [`crate::Simulation::set_init`] does).
/// * `opts`: the solver options; the loss's [`Loss::checkpoints`] replace
///   `saveat`, and dense output is switched off.
///
/// The adjoint's tests compare with it; [`super::SensitivityProblem::gradient`]
/// chooses the width itself ([`gradient_of_width`]).
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn gradient<M: Model + Sync, S: Slots + Sync, L: Loss>(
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
    let width = match prepare::<M>(p, wrt)?.len() {
        0 | 1 => 1,
        d => chunk_width(d),
    };
    let passes = Passes {
        model,
        slots,
        p,
        init,
        t0,
        t1,
    };
    gradient_of_width(&passes, opts, wrt, loss, width)
}

/// The value and gradient of `loss` of the solve of `passes` with respect
/// to `wrt` with `width` directions per pass: 1 (`Dual64`), 2, 4, 8 or 16
/// (`DualSVec64<width>`). The loss's [`Loss::checkpoints`] replace the
/// `saveat` of `opts`, and dense output is switched off.
pub(crate) fn gradient_of_width<M: Model + Sync, S: Slots + Sync, L: Loss>(
    passes: &Passes<'_, M, S>,
    opts: &Options,
    wrt: &Wrt,
    loss: &L,
    width: usize,
) -> Result<Gradient, GradientError> {
    let dirs = prepare::<M>(passes.p, wrt)?;
    let o = loss_options::<M, L>(opts, loss, passes.t0, passes.t1)?;
    match width {
        1 => chunked::<M, S, L, Dual64>(passes, &o, dirs, loss, 1),
        2 => chunked::<M, S, L, DualSVec64<2>>(passes, &o, dirs, loss, 2),
        4 => chunked::<M, S, L, DualSVec64<4>>(passes, &o, dirs, loss, 4),
        8 => chunked::<M, S, L, DualSVec64<8>>(passes, &o, dirs, loss, 8),
        16 => chunked::<M, S, L, DualSVec64<16>>(passes, &o, dirs, loss, 16),
        width => Err(SimError::from(RequestError::ForwardWidth {
            width,
            widths: &WIDTHS,
        })
        .into()),
    }
}

/// The widths [`gradient_of_width`] runs.
pub(crate) const WIDTHS: [usize; 5] = [1, 2, 4, 8, 16];

/// The gradient from the primal and passes in `T` of `width` directions.
fn chunked<M: Model + Sync, S: Slots + Sync, L: Loss, T: Scalar>(
    passes: &Passes<'_, M, S>,
    opts: &Options,
    dirs: Vec<Direction>,
    loss: &L,
    width: usize,
) -> Result<Gradient, GradientError> {
    let (primal, trajs) = passes.with_primal::<T>(opts, &dirs, width, &loss.observed())?;
    // The primal last, as the adjoint does.
    let losses = trajs
        .iter()
        .map(|traj| loss.eval(traj))
        .collect::<Result<Vec<T>, _>>()?;
    let value = loss.eval(&primal)?;
    let mut grad = Vec::with_capacity(dirs.len());
    let mut value_spread = 0.0f64;
    for (chunk, l) in dirs.chunks(width).zip(losses) {
        value_spread = value_spread.max((l.value() - value).abs());
        grad.extend((0..chunk.len()).map(|j| l.partial(j)));
    }
    let pass_stats: Vec<Stats> = trajs.iter().map(Trajectory::stats).collect();
    finished::<M>(Gradient {
        value,
        gradient: grad,
        directions: dirs,
        method: Method::Forward { width },
        passes: pass_stats.len(),
        value_spread,
        stats: sum_stats(&pass_stats) + primal.stats(),
        pass_stats,
    })
}

/// The sensitivities `∂x(t_k)/∂(wrt)` of the states at every save time of
/// `opts` (which must be given times, [`SaveAt::Times`] or [`SaveAt::Every`]:
/// the passes take different steps, so "every step" would not line up).
///
/// The dense output is switched off. Passes of [`chunk_width`] directions.
pub(crate) fn trajectory_sensitivities<M: Model + Sync, S: Slots + Sync>(
    passes: &Passes<'_, M, S>,
    opts: &Options,
    wrt: &Wrt,
) -> Result<TrajectorySensitivities, GradientError> {
    if opts.saveat == SaveAt::Steps {
        return Err(SimError::from(RequestError::NeedsSaveTimes).into());
    }
    let dirs = prepare::<M>(passes.p, wrt)?;
    let o = opts.clone().dense(false);
    if chunk_width(dirs.len()) == 16 {
        sensitivities::<M, S, DualSVec64<16>>(passes, &o, dirs, 16)
    } else {
        sensitivities::<M, S, DualSVec64<8>>(passes, &o, dirs, 8)
    }
}

/// [`trajectory_sensitivities`] with passes in `T` of `width` directions.
fn sensitivities<M: Model + Sync, S: Slots + Sync, T: Scalar>(
    passes: &Passes<'_, M, S>,
    opts: &Options,
    dirs: Vec<Direction>,
    width: usize,
) -> Result<TrajectorySensitivities, GradientError> {
    let n = M::STATES.len();
    let (primal, trajs) = passes.with_primal::<T>(opts, &dirs, width, &[])?;
    let mut sens = vec![DMatrix::zeros(n, dirs.len()); primal.len()];
    let mut value_spread = 0.0f64;
    for (c, (chunk, traj)) in dirs.chunks(width).zip(&trajs).enumerate() {
        for (k, s) in sens.iter_mut().enumerate() {
            for (i, (xi, &vi)) in traj.saved(k).iter().zip(primal.saved(k)).enumerate() {
                value_spread = value_spread.max((xi.value() - vi).abs());
                for j in 0..chunk.len() {
                    s[(i, c * width + j)] = xi.partial(j);
                }
            }
        }
    }
    let pass_stats: Vec<Stats> = trajs.iter().map(Trajectory::stats).collect();
    Ok(TrajectorySensitivities {
        times: primal.times().to_vec(),
        states: (0..primal.len())
            .map(|k| primal.saved(k).to_vec())
            .collect(),
        sensitivities: sens,
        passes: pass_stats.len(),
        directions: dirs,
        value_spread,
        stats: sum_stats(&pass_stats) + primal.stats(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_are_wide_only_when_that_saves_rounds_of_passes() {
        let in_pool = |threads: usize, d: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| chunk_width(d))
        };
        // 232 weights: 15 passes of 16 beat 29 passes of 8 on 2 threads ...
        assert_eq!(in_pool(2, 232), 16);
        // ... but not when every pass of 8 has a thread of its own.
        assert_eq!(in_pool(32, 232), 8);
        // Few directions: one or two passes of 8 side by side.
        assert_eq!(in_pool(2, 10), 8);
        assert_eq!(in_pool(1, 8), 8);
        assert_eq!(pass_rounds(232, 16, 2), 8);
    }
}
