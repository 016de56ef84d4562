//! The discrete adjoint of a whole solve, for every method: a forward solve
//! that tapes its steps ([`record`]), and a backward sweep through them
//! ([`Recording::sweep`]) that calls each method's reverse step.
//!
//! # Tapes and checkpoints
//!
//! Every accepted step is logged with its times ([`StepTimes`]: start,
//! size, end, the times of its first and last stages, four numbers). What
//! a method's reverse step reads of a step (its tape: the step start and
//! the stages, for Rodas4 also the LU factors of `W`) is either kept for
//! every step (the default; memory `steps · tape`, with tape `(1 + s)·n`
//! numbers for an explicit method of `s` stages and `7n + n² + n` for
//! Rodas4), or, with [`crate::Options::adjoint_stored_steps`]`(k)`, only
//! the state at every `k`-th step start is kept (`⌈steps / k⌉ · n`
//! numbers) and the sweep recomputes the tapes of one segment of `k` steps
//! at a time, from its start and the logged step sizes (`k · tape`
//! numbers at once). Recomputing costs one more forward solve's worth of
//! right-hand sides (every step once, without rejections), and gives the
//! tapes of the forward solve to the bit: the same arithmetic on the same
//! numbers.
//!
//! # The sweep
//!
//! From the adjoints of the saved states and of the final state, the sweep
//! runs from the last step to the first: a save point at a step's end adds
//! to the adjoint of the step's new point, one inside the step goes to the
//! method's reverse step with its `θ`, which pulls the new point's adjoint
//! back to the step's start ([`ReverseStep::vjp_step`]), adding the
//! parameter adjoints on the way ([`Pullback`]).

use super::integrate::{Observer, solve_observed};
use super::method::{Method, StepTimes};
use super::rhs::{Failure, Rhs};
use super::rk4::Rk4;
use super::rosenbrock::Rodas4;
use super::tsit5::Tsit5;
use crate::events::jump::{Replay, jump_vjp};
use crate::linalg::add;
use crate::trajectory::Event;
use crate::trajectory::Trajectory;
use crate::{Model, Options, Scalar, SimError, Slots, Solver};

/// The reverse of one method's step, in `f64`, from its tape.
pub(crate) trait ReverseStep {
    /// The reverse step with its buffers for `n` states.
    fn with_states(n: usize) -> Self;

    /// Pulls `y_bar`, the adjoint of the step's new point, back to the
    /// adjoint of its start (written into `y_bar`), given the adjoints
    /// `s̄` of the save points inside the step at their `θ ∈ (0, 1)`;
    /// adds the parameter adjoints to `pb`.
    fn vjp_step<M: Model, S: Slots>(
        &mut self,
        pb: &mut Pullback<'_, M, S>,
        st: &StepTimes,
        tape: &[f64],
        saves: &[(f64, &[f64])],
        y_bar: &mut [f64],
    ) -> Result<(), SimError>;
}

/// What the inner derivative of [`Pullback::second_order`] runs along.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Along<'d> {
    /// The states, along `d`.
    State(&'d [f64]),
    /// Time.
    Time,
}

/// The right-hand side in reverse: vector–Jacobian products of `f` (and the
/// second-order ones Rosenbrock methods need), accumulating `p̄`.
pub(crate) struct Pullback<'a, M, S> {
    model: &'a M,
    slots: &'a S,
    p: &'a [f64],
    /// Adjoint of the whole parameter vector.
    pub p_bar: Vec<f64>,
    /// Calls of [`Model::derivatives_vjp`].
    pub evaluations: usize,
    /// Scratch of the second-order products: a shifted state, one
    /// product, and the sums of products.
    shifted: Vec<f64>,
    xs: Vec<f64>,
    ps: Vec<f64>,
    x_sum: Vec<f64>,
    p_sum: Vec<f64>,
}

impl<'a, M: Model, S: Slots> Pullback<'a, M, S> {
    fn new(model: &'a M, slots: &'a S, p: &'a [f64]) -> Self {
        Pullback {
            model,
            slots,
            p,
            p_bar: vec![0.0; p.len()],
            evaluations: 0,
            shifted: Vec::new(),
            xs: Vec::new(),
            ps: Vec::new(),
            x_sum: Vec::new(),
            p_sum: Vec::new(),
        }
    }

    /// `x_bar = (∂f/∂x)ᵀ·v_bar` at `(t, x)` (overwritten); adds
    /// `(∂f/∂p)ᵀ·v_bar` to [`Pullback::p_bar`].
    pub(crate) fn vjp(
        &mut self,
        t: f64,
        x: &[f64],
        v_bar: &[f64],
        x_bar: &mut [f64],
    ) -> Result<(), SimError> {
        x_bar.fill(0.0);
        self.evaluations += 1;
        self.model
            .derivatives_vjp(t, x, self.p, self.slots, v_bar, x_bar, &mut self.p_bar)
            .map_err(|source| SimError::Model { t, source })
    }

    /// Adds `∇ Σₘ wₘᵀ·(∂f/∂(x, t)·dₘ)` at `(t, x)` (the gradient in the
    /// states to `x_bar`, in the parameters to [`Pullback::p_bar`]): the
    /// derivatives of the Jacobian products `J·d` (`Along::State(d)`) and
    /// of `f_t` (`Along::Time`) that a linearly implicit step contains.
    ///
    /// `∇ₓ(wᵀ·J·d)` is the derivative along `d` of the vector–Jacobian
    /// product `Jᵀw`, taken as the central difference of two exact products
    /// (exact for models quadratic in the states, `O(δ²)`, about 1e-10
    /// relative, otherwise); `∇(wᵀ·f_t)` as the one-sided second-order
    /// difference in time of the products (forward, so that a stop just
    /// behind `t` is not crossed; left out if the model refuses a later
    /// time, past the span). These are the differences forward mode's
    /// Rodas4 takes of `J'·k` and of `f_t`'s partials. Nested dual numbers
    /// would be exact for plain expressions, but the first-order chain rules
    /// of the runtime's special functions and the implicit-function step of
    /// torn loops drop their second-order parts, while the products are
    /// exact everywhere (generated reverse mode, slots by their own VJPs).
    pub(crate) fn second_order(
        &mut self,
        t: f64,
        x: &[f64],
        pairs: &[(Along<'_>, &[f64])],
        x_bar: &mut [f64],
    ) -> Result<(), SimError> {
        let n = x.len();
        let xmax = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for &(along, w) in pairs {
            if w.iter().all(|&v| v == 0.0) {
                continue;
            }
            self.clear_sums(n);
            let complete = match along {
                Along::State(d) => {
                    let dmax = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                    if dmax == 0.0 || !dmax.is_finite() {
                        continue;
                    }
                    let delta =
                        f64::EPSILON.cbrt() * xmax.max(1e-3 * dmax).max(f64::MIN_POSITIVE) / dmax;
                    for sign in [1.0, -1.0] {
                        for ((s, &xi), &di) in self.shifted.iter_mut().zip(x).zip(d) {
                            *s = xi + sign * delta * di;
                        }
                        self.add_vjp(t, w, sign * 0.5 / delta)?;
                    }
                    true
                }
                Along::Time => {
                    let tau = f64::EPSILON.cbrt() * t.abs().max(1.0);
                    self.shifted.copy_from_slice(x);
                    // The later times first: if the model refuses one, the
                    // term is left out (as forward mode does).
                    self.add_vjp(t + tau, w, 2.0 / tau).is_ok()
                        && self.add_vjp(t + 2.0 * tau, w, -0.5 / tau).is_ok()
                        && {
                            self.add_vjp(t, w, -1.5 / tau)?;
                            true
                        }
                }
            };
            if complete {
                add(x_bar, &self.x_sum, 1.0);
                add(&mut self.p_bar, &self.p_sum, 1.0);
            }
        }
        Ok(())
    }

    /// Zeroes the sums of [`Pullback::add_vjp`] (and sizes the buffers).
    fn clear_sums(&mut self, n: usize) {
        for (v, len) in [
            (&mut self.x_sum, n),
            (&mut self.p_sum, self.p.len()),
            (&mut self.shifted, n),
        ] {
            v.clear();
            v.resize(len, 0.0);
        }
    }

    /// Adds `c·(Jᵀw, f_pᵀw)` at `(t, shifted)` to the sums.
    fn add_vjp(&mut self, t: f64, w: &[f64], c: f64) -> Result<(), SimError> {
        let n = w.len();
        self.xs.clear();
        self.xs.resize(n, 0.0);
        self.ps.clear();
        self.ps.resize(self.p.len(), 0.0);
        self.evaluations += 1;
        self.model
            .derivatives_vjp(
                t,
                &self.shifted,
                self.p,
                self.slots,
                w,
                &mut self.xs,
                &mut self.ps,
            )
            .map_err(|source| SimError::Model { t, source })?;
        add(&mut self.x_sum, &self.xs, c);
        add(&mut self.p_sum, &self.ps, c);
        Ok(())
    }
}

impl<T> Taped<T> {
    /// Pulls the adjoint of the state after the event (`y_bar`) back to
    /// the state before it, adding to the parameters' adjoint.
    fn pull_back<M: Model, S: Slots>(
        &self,
        model: &M,
        slots: &S,
        p: &[f64],
        y_bar: &mut [f64],
        p_bar: &mut [f64],
    ) -> Result<(), SimError> {
        jump_vjp(
            model,
            slots,
            p,
            self.t,
            &self.left,
            self.trigger,
            &self.replay,
            y_bar,
            p_bar,
        )
    }
}

/// Which method a recording's steps belong to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Tsit5,
    Rk4,
    Rodas4,
}

/// The forward solve's log and tapes (see the [module docs](self)).
#[derive(Debug, Clone)]
struct Taping<T> {
    /// `Some(k)`: a checkpoint every `k` steps instead of every tape.
    every: Option<usize>,
    log: Vec<StepTimes>,
    /// The state at every `k`-th step start, `n` entries each.
    checkpoints: Vec<T>,
    /// Every step's tape (without checkpoints).
    tapes: Vec<f64>,
    /// The events, in order.
    events: Vec<Taped<T>>,
}

/// An event of the taped solve.
#[derive(Debug, Clone)]
struct Taped<T> {
    /// Accepted steps before it: it sits at the end of step `steps − 1`.
    steps: usize,
    t: f64,
    trigger: Option<usize>,
    /// The real parts of the state before it.
    left: Vec<f64>,
    /// The state after it, from which the solve went on.
    right: Vec<T>,
    replay: Replay,
}

impl<T: Scalar> Observer<T> for Taping<T> {
    fn accepted<Me: Method<T>>(&mut self, method: &Me, st: &StepTimes, y: &[T]) {
        match self.every {
            None => method.record(y, &mut self.tapes),
            Some(k) if self.log.len().is_multiple_of(k) => self.checkpoints.extend_from_slice(y),
            Some(_) => {}
        }
        self.log.push(*st);
    }

    fn event(&mut self, event: &Event<T>, replay: &Replay) {
        self.events.push(Taped {
            steps: self.log.len(),
            t: event.t,
            trigger: event.trigger,
            left: event.left.iter().map(Scalar::value).collect(),
            right: event.right.clone(),
            replay: replay.clone(),
        });
    }
}

/// A taped forward solve, ready for backward sweeps.
#[derive(Debug, Clone)]
pub(crate) struct Recording<T> {
    kind: Kind,
    trajectory: Trajectory<T>,
    /// The parameters the forward solve ran with (recomputation reuses them).
    p: Vec<T>,
    taping: Taping<T>,
}

/// What a backward sweep returns.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Adjoints {
    /// Adjoint of the initial state.
    pub x0_bar: Vec<f64>,
    /// Adjoint of the whole parameter vector.
    pub p_bar: Vec<f64>,
    /// Right-hand-side evaluations of the sweep (pullbacks and recomputed steps).
    pub evaluations: usize,
    /// The most step tapes held at once.
    pub stored_steps: usize,
}

/// Solves as [`crate::solve`] does, taping every accepted step for the
/// discrete adjoint (see the [module docs](self)); the trajectory has the
/// options' save points.
#[allow(clippy::too_many_arguments)]
pub(crate) fn record<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    x0: &[T],
    t0: f64,
    t1: f64,
    opts: &Options,
) -> Result<Recording<T>, SimError> {
    let kind = match opts.solver {
        Solver::Tsit5 => Kind::Tsit5,
        Solver::Rk4 { .. } => Kind::Rk4,
        Solver::Rodas4 => Kind::Rodas4,
    };
    let mut taping = Taping {
        every: opts.adjoint_stored_steps,
        log: Vec::new(),
        checkpoints: Vec::new(),
        tapes: Vec::new(),
        events: Vec::new(),
    };
    let trajectory = solve_observed(model, slots, p, x0, t0, t1, opts, &mut taping)?;
    Ok(Recording {
        kind,
        trajectory,
        p: p.to_vec(),
        taping,
    })
}

impl<T: Scalar> Recording<T> {
    /// The forward solve's trajectory.
    pub(crate) fn trajectory(&self) -> &Trajectory<T> {
        &self.trajectory
    }

    /// The backward sweep from the adjoints of the saved states
    /// (`len·n`, save point after save point) and of the final state.
    /// `p` are the real parts of the forward solve's parameters; `wanted`
    /// the parameters whose adjoints are needed beyond first-order
    /// products (all of [`Adjoints::p_bar`] is filled from those).
    pub(crate) fn sweep<M: Model, S: Slots>(
        &self,
        model: &M,
        slots: &S,
        p: &[f64],
        saved_bar: &[f64],
        final_bar: &[f64],
    ) -> Result<Adjoints, SimError> {
        let args = (model, slots, p, saved_bar, final_bar);
        match self.kind {
            Kind::Tsit5 => self.sweep_with::<Tsit5<T>, M, S>(args),
            Kind::Rk4 => self.sweep_with::<Rk4<T>, M, S>(args),
            Kind::Rodas4 => self.sweep_with::<Rodas4<T>, M, S>(args),
        }
    }

    #[allow(clippy::type_complexity)]
    fn sweep_with<Me: Method<T>, M: Model, S: Slots>(
        &self,
        (model, slots, p, saved_bar, final_bar): (&M, &S, &[f64], &[f64], &[f64]),
    ) -> Result<Adjoints, SimError> {
        let n = self.trajectory.n_states();
        let log = &self.taping.log;
        let steps = log.len();
        let len = Me::tape_len(n);
        let times = self.trajectory.times();
        let mut reverse = Me::Reverse::with_states(n);
        let mut pb = Pullback::new(model, slots, p);
        let mut y_bar = final_bar.to_vec();
        // Save points not yet swept, from the last backwards.
        let mut next_save = times.len();
        let segment = self.taping.every.unwrap_or(steps.max(1));
        let mut recomputed = Vec::new();
        let mut evaluations = 0;
        let mut events = self.taping.events.iter().rev().peekable();
        let mut stored_steps = 0;
        let mut end = steps;
        while end > 0 {
            let start = (end - 1) / segment * segment;
            let (tapes, base) = match self.taping.every {
                None => (&self.taping.tapes[..], 0),
                Some(_) => {
                    let c = start / segment;
                    let y = &self.taping.checkpoints[c * n..(c + 1) * n];
                    recomputed.clear();
                    evaluations += self.recompute::<Me, M, S>(
                        model,
                        slots,
                        (start, &log[start..end]),
                        y,
                        &mut recomputed,
                    )?;
                    (&recomputed[..], start)
                }
            };
            stored_steps = stored_steps.max(tapes.len() / len.max(1));
            for step in (start..end).rev() {
                let st = &log[step];
                while let Some(event) = events.next_if(|e| e.steps == step + 1) {
                    // Every step saved: the right value is saved after the left one.
                    if next_save >= 2
                        && times[next_save - 1] == event.t
                        && times[next_save - 2] == event.t
                    {
                        next_save -= 1;
                        add(
                            &mut y_bar,
                            &saved_bar[next_save * n..(next_save + 1) * n],
                            1.0,
                        );
                    }
                    event.pull_back(model, slots, p, &mut y_bar, &mut pb.p_bar)?;
                }
                let mut saves = Vec::new();
                while next_save > 0 && times[next_save - 1] > st.t {
                    next_save -= 1;
                    let s_bar = &saved_bar[next_save * n..(next_save + 1) * n];
                    let ts = times[next_save];
                    if ts == st.t_new {
                        add(&mut y_bar, s_bar, 1.0);
                    } else {
                        saves.push(((ts - st.t) / st.h, s_bar));
                    }
                }
                let tape = &tapes[(step - base) * len..(step - base + 1) * len];
                reverse.vjp_step(&mut pb, st, tape, &saves, &mut y_bar)?;
            }
            end = start;
        }
        // Save points at the start, which hold the state after the initial event.
        while next_save > 0 {
            next_save -= 1;
            add(
                &mut y_bar,
                &saved_bar[next_save * n..(next_save + 1) * n],
                1.0,
            );
        }
        if let Some(initial) = events.next() {
            initial.pull_back(model, slots, p, &mut y_bar, &mut pb.p_bar)?;
        }
        Ok(Adjoints {
            x0_bar: y_bar,
            evaluations: evaluations + pb.evaluations,
            p_bar: pb.p_bar,
            stored_steps,
        })
    }

    /// Retakes the logged steps `log` (the first of which is step `first`)
    /// from the state `y` with the forward solve's parameters, appending
    /// their tapes and going on after an event from its right value;
    /// returns the evaluations.
    fn recompute<Me: Method<T>, M: Model, S: Slots>(
        &self,
        model: &M,
        slots: &S,
        (first, log): (usize, &[StepTimes]),
        y: &[T],
        tapes: &mut Vec<f64>,
    ) -> Result<usize, SimError> {
        let n = y.len();
        let mut rhs = Rhs::new(model, slots, &self.p);
        let mut method = Me::with_states(n);
        let mut y = y.to_vec();
        let mut y_new = vec![T::zero(); n];
        let mut events = self
            .taping
            .events
            .iter()
            .filter(|e| e.steps > first)
            .peekable();
        for (step, st) in (first..).zip(log) {
            let fail = Failure::into_error::<M>;
            rhs.eval(st.t_first, &y, method.first_derivative_mut())
                .map_err(fail)?;
            method
                .prepare(model, slots, &mut rhs, st.t_first, &y)
                .map_err(fail)?;
            method
                .step(&mut rhs, st.t, st.h, st.t_end, &y, &mut y_new, None)
                .map_err(fail)?;
            method.record(&y, tapes);
            std::mem::swap(&mut y, &mut y_new);
            if let Some(event) = events.next_if(|e| e.steps == step + 1) {
                y.copy_from_slice(&event.right);
            }
        }
        Ok(rhs.evaluations)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::Oscillator;

    /// The adjoint of `x(T)` with every tape stored and with checkpoints
    /// every 300 steps, over 10⁵ fixed RK4 steps and 2·10⁴ adaptive
    /// Tsit5 steps with save points.
    #[test]
    fn checkpointed_sweeps_equal_stored_ones_within_the_bound() {
        let p = [1.0, 1.3];
        let x0 = [1.0, 0.0];
        let cases = [
            (
                Options::default()
                    .solver(Solver::Rk4 { dt: 1e-4 })
                    .dense(false),
                10.0,
                100_000,
            ),
            (
                Options::default()
                    .rtol(1e-12)
                    .atol(1e-12)
                    .dense(false)
                    .saveat(vec![1.0, 17.3, 50.0]),
                50.0,
                0,
            ),
        ];
        for (opts, t1, steps) in cases {
            let stored = record(&Oscillator, &(), &p, &x0, 0.0, t1, &opts).unwrap();
            let bounded = opts.clone().adjoint_stored_steps(300);
            let check = record(&Oscillator, &(), &p, &x0, 0.0, t1, &bounded).unwrap();
            let n_steps = stored.taping.log.len();
            if steps > 0 {
                assert_eq!(n_steps, steps);
            }
            assert_eq!(check.taping.log, stored.taping.log, "the same steps");
            assert_eq!(check.taping.checkpoints.len(), n_steps.div_ceil(300) * 2);
            assert!(check.taping.tapes.is_empty());
            let saves = stored.trajectory().len();
            let saved_bar: Vec<f64> = (0..2 * saves).map(|i| 0.1 * i as f64 - 0.2).collect();
            let final_bar = [1.0, -0.5];
            let a = stored
                .sweep(&Oscillator, &(), &p, &saved_bar, &final_bar)
                .unwrap();
            let b = check
                .sweep(&Oscillator, &(), &p, &saved_bar, &final_bar)
                .unwrap();
            assert_eq!(a.stored_steps, n_steps);
            assert!(b.stored_steps <= 300, "{} tapes held", b.stored_steps);
            for (u, v) in a
                .x0_bar
                .iter()
                .chain(&a.p_bar)
                .zip(b.x0_bar.iter().chain(&b.p_bar))
            {
                assert!((u - v).abs() <= 1e-12 * u.abs().max(1.0), "{u} vs {v}");
            }
            // And the gradient is the derivative of x(T): for w2, against
            // the closed form of the oscillator without saves.
            if saves == 0 {
                // x = cos(w t), w = √w2: ∂x/∂w2 = −t sin(w t) / (2w); v' term.
                let w = p[1].sqrt();
                let (c, s) = ((w * t1).cos(), (w * t1).sin());
                let dx = -t1 * s / (2.0 * w);
                let dv = -(s / (2.0 * w) + t1 * c / 2.0);
                let want = final_bar[0] * dx + final_bar[1] * dv;
                assert!((a.p_bar[1] - want).abs() < 1e-7, "{} vs {want}", a.p_bar[1]);
            }
        }
    }
}
