//! The integrator loop: time, step sizes, stops, saving and statistics,
//! for any [`Method`] and any [`Scalar`].
//!
//! Stops (user tstops, the model's time events, and `t1`) are landed on
//! exactly: a step that would reach within 1 % of a stop is shortened to end
//! on it, and the new time is the stop itself, not `t + h` rounded. The
//! stages at the end of such a step see the right-hand side from the left
//! (time just below the stop) and the first derivative after it is
//! evaluated afresh just above the stop, so a right-hand side that jumps at
//! a stop (`if t < 0.5 {..} else {..}`, or `<=`) is integrated piece by piece.

use super::controller::PiController;
use super::hybrid::Hybrid;
use super::initial_step::initial_step;
use super::method::{Method, StepTimes};
use super::norm::{dominant_partial, error_norm};
use super::plan::Plan;
use super::record::Recorder;
use super::rhs::{Failure, Rhs, is_finite};
use super::rk4::Rk4;
use super::rosenbrock::Rodas4;
use super::tsit5::Tsit5;
use crate::error::{check_parameters, check_states};
use crate::events::iterate::Instant;
use crate::events::jump::Replay;
use crate::trajectory::{Event, Stats, Trajectory};
use crate::{ErrorNorm, Model, Options, Scalar, SimError, Slots, Solver};

/// Solves `x' = f(t, x, p)` of `model` from `x(t0) = x0` to `t1`.
///
/// Generic over the scalar: with a dual number type, seeded on entries of
/// `p` or `x0`, the saved states carry the derivatives of the trajectory
/// (forward-mode sensitivities through the solver, step-size control
/// included; see [`crate::ErrorNorm`]). The model's
/// [`Model::time_events`] (at the real parts of `p`) are added to the
/// tstops. Buffers are allocated once per solve; the right-hand side is
/// called without allocation.
///
/// Errors are values: invalid options, a non-finite derivative, a model
/// error, a collapsing step or an exhausted step budget each come back as a
/// [`SimError`].
pub fn solve<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    x0: &[T],
    t0: f64,
    t1: f64,
    opts: &Options,
) -> Result<Trajectory<T>, SimError> {
    solve_observed(model, slots, p, x0, t0, t1, opts, &mut ())
}

/// What sees every accepted step of a solve besides the saving (the
/// adjoint's tape).
pub(crate) trait Observer<T: Scalar> {
    /// Called after each accepted step from `y` (the method still holds
    /// the step's stages).
    fn accepted<Me: Method<T>>(&mut self, method: &Me, st: &StepTimes, y: &[T]);

    /// Called after each event (after the accepted step that ends on it,
    /// or before the first step for the initial event), with what
    /// re-running its jump needs.
    fn event(&mut self, _event: &Event<T>, _replay: &Replay) {}
}

impl<T: Scalar> Observer<T> for () {
    #[inline]
    fn accepted<Me: Method<T>>(&mut self, _: &Me, _: &StepTimes, _: &[T]) {}
}

/// [`solve`], showing every accepted step to `obs`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn solve_observed<M: Model, S: Slots, T: Scalar, O: Observer<T>>(
    model: &M,
    slots: &S,
    p: &[T],
    x0: &[T],
    t0: f64,
    t1: f64,
    opts: &Options,
    obs: &mut O,
) -> Result<Trajectory<T>, SimError> {
    check_states::<M>("the initial state", x0.len())?;
    check_parameters::<M>(p.len())?;
    if let Some(i) = x0.iter().position(|x| !is_finite(x)) {
        return Err(SimError::NonFiniteInput {
            kind: "initial value of state",
            name: M::STATES[i].to_string(),
            value: x0[i].value(),
        });
    }
    if let Some(i) = p.iter().position(|x| !is_finite(x)) {
        return Err(SimError::NonFiniteInput {
            kind: "parameter",
            name: M::PARAMETERS
                .get(i)
                .map_or_else(|| format!("entry {i}"), |n| n.to_string()),
            value: p[i].value(),
        });
    }
    let p_values: Vec<f64> = p.iter().map(|v| v.value()).collect();
    let mut stops = model.time_events(&p_values);
    let mut x0 = x0.to_vec();
    let mut hybrid = Hybrid::new(model, slots, p, t0, t1);
    let mut initial = None;
    if let Some(h) = &mut hybrid {
        let (ticks, event) = h.start(t0, t1, &mut x0)?;
        stops.extend(ticks);
        if let Some(event) = &event {
            obs.event(event, &h.replay(Instant::Initial));
        }
        initial = event;
    }
    let plan = opts.plan(t0, t1, M::STATES, &stops)?;
    let mut rhs = Rhs::new(model, slots, p);
    let run = Run {
        model,
        slots,
        x0: &x0,
        plan: &plan,
        hybrid,
        initial,
    };
    match (opts.solver, plan.fixed_dt) {
        (Solver::Tsit5, None) => run.adaptive::<Tsit5<T>, _>(&mut rhs, obs),
        (Solver::Tsit5, Some(dt)) => run.fixed::<Tsit5<T>, _>(&mut rhs, dt, obs),
        (Solver::Rodas4, None) => run.adaptive::<Rodas4<T>, _>(&mut rhs, obs),
        (Solver::Rodas4, Some(dt)) => run.fixed::<Rodas4<T>, _>(&mut rhs, dt, obs),
        (Solver::Rk4 { .. }, Some(dt)) => run.fixed::<Rk4<T>, _>(&mut rhs, dt, obs),
        (Solver::Rk4 { .. }, None) => unreachable!("a plan for RK4 always has its dt"),
    }
}

/// The largest float below `t`.
pub(crate) fn below(t: f64) -> f64 {
    if t > 0.0 {
        f64::from_bits(t.to_bits() - 1)
    } else if t < 0.0 {
        f64::from_bits(t.to_bits() + 1)
    } else {
        -f64::from_bits(1)
    }
}

/// The smallest float above `t`.
pub(crate) fn above(t: f64) -> f64 {
    -below(-t)
}

/// Smallest step the adaptive loop accepts to take at time `t`: 16 units
/// in the last place of `t`, but at least of `min(span, 1)` (so that near
/// `t = 0` a collapsing step is caught before it reaches the subnormals,
/// while a huge span does not demand huge steps from its start).
fn min_step(t: f64, span: f64) -> f64 {
    16.0 * f64::EPSILON * t.abs().max(span.min(1.0))
}

/// What a loop solves.
struct Run<'r, M, S, T> {
    model: &'r M,
    slots: &'r S,
    /// The initial state after the initial event.
    x0: &'r [T],
    plan: &'r Plan,
    /// The model's events, if it has any.
    hybrid: Option<Hybrid<'r, M, S, T>>,
    /// The initial event, if it changed anything.
    initial: Option<Event<T>>,
}

impl<M: Model, S: Slots, T: Scalar> Run<'_, M, S, T> {
    /// Adaptive loop (Tsit5, Rodas4): PI control, FSAL, stops, rejection of
    /// non-finite stages by step reduction.
    fn adaptive<Me: Method<T>, O: Observer<T>>(
        self,
        rhs: &mut Rhs<'_, M, S, T>,
        obs: &mut O,
    ) -> Result<Trajectory<T>, SimError> {
        let Run {
            model,
            slots,
            x0,
            plan,
            mut hybrid,
            initial,
        } = self;
        let n = x0.len();
        let (t0, t1) = (plan.t0, plan.t1);
        let span = t1 - t0;
        let mut method = Me::with_states(n);
        let mut y = x0.to_vec();
        let mut y_new = vec![T::zero(); n];
        let mut err = vec![T::zero(); n];
        let mut rec = Recorder::start::<Me>(plan, &y, initial);
        let newton = crate::nonlinear::newton_stats();
        rhs.eval(t0, &y, method.first_derivative_mut())
            .map_err(Failure::into_error::<M>)?;
        let mut h = match plan.initial_step {
            Some(h) => h,
            None => {
                let f0 = method.first_derivative_mut().to_vec();
                initial_step(
                    rhs,
                    t0,
                    &y,
                    &f0,
                    plan,
                    Me::EMBEDDED_ORDER,
                    plan.max_step.min(plan.stops[0] - t0),
                )
            }
        };
        let mut ctrl = PiController::new(Me::EMBEDDED_ORDER + 1);
        let mut stats = Stats::default();
        let mut stop = 0;
        let mut t = t0;
        // Why the last attempt failed, if a stage could not be evaluated.
        let mut failure: Option<Failure> = None;
        // The time of the first derivative at a new step start, until prepared.
        let mut fresh = Some(t0);
        // The time of the first derivative of the step from `t`.
        let mut t_first = t0;
        // Accepted steps that the method's stability limited.
        let mut stability_limited = 0usize;
        while t < t1 {
            let steps = stats.accepted_steps + stats.rejected_steps;
            if steps >= plan.max_steps {
                return Err(SimError::MaxSteps {
                    t,
                    steps,
                    stiff: 2 * stability_limited > stats.accepted_steps,
                });
            }
            if let Some(tf) = fresh.take() {
                t_first = tf;
                method
                    .prepare(model, slots, rhs, tf, &y)
                    .map_err(Failure::into_error::<M>)?;
            }
            h = h.min(plan.max_step);
            if h.is_nan() || h < min_step(t, span) {
                return Err(match failure {
                    Some(f) => f.into_error::<M>(),
                    None => SimError::StepSizeUnderflow {
                        t,
                        h,
                        partial: match plan.error_norm {
                            ErrorNorm::WithPartials => {
                                dominant_partial(&err, &y, &y_new, &plan.atol, plan.rtol)
                            }
                            ErrorNorm::ValuesOnly => None,
                        },
                    },
                });
            }
            let next_stop = plan.stops[stop];
            let mut lands = t + 1.01 * h >= next_stop;
            let (mut h_step, mut t_new, mut t_end) = if lands {
                (next_stop - t, next_stop, below(next_stop))
            } else {
                (h, t + h, t + h)
            };
            failure = None;
            t_end = t_end.max(t);
            let e = match method.step(rhs, t, h_step, t_end, &y, &mut y_new, Some(&mut err)) {
                Ok(()) => error_norm(&err, &y, &y_new, &plan.atol, plan.rtol, plan.error_norm),
                Err(f) => {
                    failure = Some(f);
                    f64::NAN
                }
            };
            let accepted = ctrl.accepts(e);
            let h_next = ctrl.next_step(h_step, e, accepted);
            if accepted {
                stats.accepted_steps += 1;
                if method.stability_limited(h_step, &y_new) {
                    stability_limited += 1;
                }
                let mut trigger = None;
                if let Some(hy) = &mut hybrid
                    && let Some((k, h_event)) =
                        hy.retake(&mut method, rhs, t, h_step, &y, &mut y_new)?
                {
                    trigger = Some(k);
                    if h_event < h_step {
                        (h_step, t_new, t_end, lands) = (h_event, t + h_event, t + h_event, false);
                    }
                }
                rec.step(&method, t, h_step, t_new, &y, &y_new);
                let st = StepTimes {
                    t,
                    h: h_step,
                    t_new,
                    t_end,
                    t_first,
                };
                obs.accepted(&method, &st, &y);
                std::mem::swap(&mut y, &mut y_new);
                t = t_new;
                let event = after_step(&mut hybrid, t, &mut y, trigger, lands, &mut rec, obs)?;
                if lands {
                    stop += 1;
                    if t < t1 {
                        rhs.eval(above(t), &y, method.first_derivative_mut())
                            .map_err(Failure::into_error::<M>)?;
                    }
                    fresh = Some(above(t));
                    // A step shortened to land keeps the size proposed before.
                    h = if h_step < h { h_next.max(h) } else { h_next };
                    if event {
                        ctrl = PiController::new(Me::EMBEDDED_ORDER + 1);
                    }
                } else if event {
                    // Restart after the event: no FSAL, a fresh controller.
                    rhs.eval(t, &y, method.first_derivative_mut())
                        .map_err(Failure::into_error::<M>)?;
                    fresh = Some(t);
                    ctrl = PiController::new(Me::EMBEDDED_ORDER + 1);
                    h = h_next;
                } else {
                    method.reuse_last();
                    fresh = Some(t);
                    h = h_next;
                }
            } else {
                stats.rejected_steps += 1;
                h = h_next;
            }
        }
        terminal(&mut hybrid, t, &mut y, &mut rec, obs)?;
        stats.derivative_evaluations = rhs.evaluations;
        (stats.jacobian_evaluations, stats.lu_factorizations) = method.linear_algebra_stats();
        stats.add_newton_since(newton);
        Ok(rec.finish(t, &y, stats))
    }

    /// Fixed-step loop (RK4, or Tsit5 without adaptivity): steps of `dt` on a
    /// grid restarted at each stop, the last step before a stop shortened to
    /// land on it.
    fn fixed<Me: Method<T>, O: Observer<T>>(
        self,
        rhs: &mut Rhs<'_, M, S, T>,
        dt: f64,
        obs: &mut O,
    ) -> Result<Trajectory<T>, SimError> {
        let Run {
            model,
            slots,
            x0,
            plan,
            mut hybrid,
            initial,
        } = self;
        let n = x0.len();
        let (t0, t1) = (plan.t0, plan.t1);
        let mut method = Me::with_states(n);
        let mut y = x0.to_vec();
        let mut y_new = vec![T::zero(); n];
        let mut rec = Recorder::start::<Me>(plan, &y, initial);
        let newton = crate::nonlinear::newton_stats();
        rhs.eval(t0, &y, method.first_derivative_mut())
            .map_err(Failure::into_error::<M>)?;
        let mut stats = Stats::default();
        let mut stop = 0;
        let (mut base, mut k) = (t0, 0usize);
        let mut t = t0;
        // The time of the first derivative of the step from `t`.
        let mut t_first = t0;
        while t < t1 {
            if stats.accepted_steps >= plan.max_steps {
                return Err(SimError::MaxSteps {
                    t,
                    steps: stats.accepted_steps,
                    stiff: false,
                });
            }
            let next_stop = plan.stops[stop];
            let grid = base + (k + 1) as f64 * dt;
            let mut lands = grid >= next_stop - 1e-9 * dt;
            let (mut t_new, mut t_end) = if lands {
                (next_stop, below(next_stop).max(t))
            } else {
                (grid, grid)
            };
            let mut h = t_new - t;
            if h <= 0.0 {
                return Err(SimError::StepSizeUnderflow {
                    t,
                    h: dt,
                    partial: None,
                });
            }
            method
                .prepare(model, slots, rhs, t_first, &y)
                .map_err(Failure::into_error::<M>)?;
            method
                .step(rhs, t, h, t_end, &y, &mut y_new, None)
                .map_err(Failure::into_error::<M>)?;
            // Without error control nothing else sees a state that overflows.
            if let Some(state) = y_new.iter().position(|v| !is_finite(v)) {
                return Err(Failure::NonFinite { t: t_new, state }.into_error::<M>());
            }
            stats.accepted_steps += 1;
            let mut trigger = None;
            if let Some(hy) = &mut hybrid
                && let Some((relation, h_event)) =
                    hy.retake(&mut method, rhs, t, h, &y, &mut y_new)?
            {
                trigger = Some(relation);
                if h_event < h {
                    (h, t_new, t_end, lands) = (h_event, t + h_event, t + h_event, false);
                }
            }
            rec.step(&method, t, h, t_new, &y, &y_new);
            let st = StepTimes {
                t,
                h,
                t_new,
                t_end,
                t_first,
            };
            obs.accepted(&method, &st, &y);
            std::mem::swap(&mut y, &mut y_new);
            t = t_new;
            let event = after_step(&mut hybrid, t, &mut y, trigger, lands, &mut rec, obs)?;
            if event && !lands {
                // The grid restarts at the event, without FSAL.
                (base, k) = (t, 0);
                t_first = t;
                rhs.eval(t, &y, method.first_derivative_mut())
                    .map_err(Failure::into_error::<M>)?;
            } else if lands {
                stop += 1;
                (base, k) = (t, 0);
                t_first = above(t);
                if t < t1 {
                    rhs.eval(t_first, &y, method.first_derivative_mut())
                        .map_err(Failure::into_error::<M>)?;
                }
            } else {
                k += 1;
                t_first = t;
                method.reuse_last();
            }
        }
        terminal(&mut hybrid, t, &mut y, &mut rec, obs)?;
        stats.derivative_evaluations = rhs.evaluations;
        (stats.jacobian_evaluations, stats.lu_factorizations) = method.linear_algebra_stats();
        stats.add_newton_since(newton);
        Ok(rec.finish(t, &y, stats))
    }
}

/// The event at the end of an accepted step (now at `(t, y)`), if the step
/// located the change of relation `trigger` or landed on a stop: recorded
/// and shown to `obs`. Returns whether one happened.
fn after_step<M: Model, S: Slots, T: Scalar, O: Observer<T>>(
    hybrid: &mut Option<Hybrid<'_, M, S, T>>,
    t: f64,
    y: &mut [T],
    trigger: Option<usize>,
    lands: bool,
    rec: &mut Recorder<T>,
    obs: &mut O,
) -> Result<bool, SimError> {
    let Some(hy) = hybrid else {
        return Ok(false);
    };
    if trigger.is_none() && !lands {
        return Ok(false);
    }
    let Some(event) = hy.event(t, y, trigger, Instant::During)? else {
        return Ok(false);
    };
    obs.event(&event, &hy.replay(Instant::During));
    rec.event(event);
    Ok(true)
}

/// The terminal event at the end of the solve, if the model has one.
fn terminal<M: Model, S: Slots, T: Scalar, O: Observer<T>>(
    hybrid: &mut Option<Hybrid<'_, M, S, T>>,
    t: f64,
    y: &mut [T],
    rec: &mut Recorder<T>,
    obs: &mut O,
) -> Result<(), SimError> {
    if let Some(hy) = hybrid
        && let Some(event) = hy.terminal(t, y)?
    {
        obs.event(&event, &hy.replay(Instant::Terminal));
        rec.event(event);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{
        Blowup, Failing, Forced, Kinked, KinkedUnannounced, Linear, Oscillator, Riccati,
    };
    use crate::{ModelError, OptionsError, SetupError, Tolerance};
    use num_dual::DualSVec64;

    #[test]
    fn neighbouring_floats() {
        assert!(below(0.5) < 0.5 && below(0.5) == 0.5 - f64::EPSILON / 4.0);
        assert!(above(0.5) > 0.5 && (above(0.5) - 0.5) == f64::EPSILON / 2.0);
        assert!(below(-1.0) < -1.0 && above(-1.0) > -1.0);
        assert!(below(0.0) < 0.0 && above(0.0) > 0.0);
    }

    #[test]
    fn tstops_are_hit_bit_for_bit() {
        let stops = vec![0.1, 1.0 / 3.0, std::f64::consts::FRAC_1_SQRT_2, 2.0];
        let opts = Options::default().tstops(stops.clone());
        let tr = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 2.5, &opts).unwrap();
        for s in &stops {
            assert!(
                tr.times().iter().any(|t| t.to_bits() == s.to_bits()),
                "tstop {s} not a step time"
            );
        }
        assert_eq!(tr.final_time().to_bits(), 2.5f64.to_bits());
        assert!(tr.times().windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn a_jump_in_the_right_hand_side_is_exact_with_a_tstop() {
        // x' = 1 before 0.5, −1 after: x(1) = 0, x(0.5) = 0.5.
        let exact = |tr: &Trajectory<f64>| tr.final_state()[0].abs();
        let opts = Options::default();
        let with_user_stop = solve(
            &KinkedUnannounced,
            &(),
            &[],
            &[0.0],
            0.0,
            1.0,
            &opts.clone().tstops(vec![0.5]),
        )
        .unwrap();
        let with_event = solve(&Kinked, &(), &[], &[0.0], 0.0, 1.0, &opts).unwrap();
        let without = solve(&KinkedUnannounced, &(), &[], &[0.0], 0.0, 1.0, &opts).unwrap();
        assert!(
            exact(&with_user_stop) < 1e-14,
            "{:e}",
            exact(&with_user_stop)
        );
        assert!(exact(&with_event) < 1e-14, "{:e}", exact(&with_event));
        assert_eq!(with_event.final_state(), with_user_stop.final_state());
        let mut x = [0.0];
        with_event.interpolate(0.5, &mut x).unwrap();
        assert!((x[0] - 0.5).abs() < 1e-14);
        // Without the stop the solver has to find the jump by rejections.
        assert!(without.stats().rejected_steps > with_event.stats().rejected_steps);
        // RK4 with the event is exact too.
        let rk = solve(
            &Kinked,
            &(),
            &[],
            &[0.0],
            0.0,
            1.0,
            &Options::default().solver(Solver::Rk4 { dt: 0.3 }),
        )
        .unwrap();
        assert!(exact(&rk) < 1e-14, "{:e}", exact(&rk));
    }

    #[test]
    fn saveat_comes_from_dense_output_without_changing_the_steps() {
        let base = Options::default().rtol(1e-8).atol(1e-10);
        let all = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 5.0, &base).unwrap();
        let grid = solve(
            &Oscillator,
            &(),
            &[1.0, 1.0],
            &[1.0, 0.0],
            0.0,
            5.0,
            &base.clone().saveat_every(0.01),
        )
        .unwrap();
        assert_eq!(all.stats(), grid.stats(), "saving must not clip steps");
        assert_eq!(grid.len(), 501);
        assert_eq!(all.len(), all.stats().accepted_steps + 1);
        for (k, &t) in grid.times().iter().enumerate() {
            assert!((grid.saved(k)[0] - t.cos()).abs() < 1e-7, "t = {t}");
        }
        assert_eq!(grid.final_state(), all.final_state());
    }

    #[test]
    fn sensitivities_through_the_solver_match_the_analytic_ones() {
        // x' = p x + 1: x(t) = (x0 + 1/p) e^{pt} − 1/p.
        type D2 = DualSVec64<2>;
        let (p, x0) = (-0.7, 0.4);
        let pd = [D2::with_partials(p, &[1.0, 0.0])];
        let xd = [D2::with_partials(x0, &[0.0, 1.0])];
        let opts = Options::default().rtol(1e-10).atol(1e-12);
        let tr = solve(&Linear, &(), &pd, &xd, 0.0, 1.0, &opts).unwrap();
        let x1 = tr.final_state()[0];
        let e = p.exp();
        let value = (x0 + 1.0 / p) * e - 1.0 / p;
        let dxdp = (x0 + 1.0 / p) * e - e / (p * p) + 1.0 / (p * p);
        let dxdx0 = e;
        assert!((x1.value() - value).abs() < 1e-9 * value.abs());
        assert!(
            (x1.partial(0) - dxdp).abs() < 1e-7 * dxdp.abs(),
            "{} vs {dxdp}",
            x1.partial(0)
        );
        assert!(
            (x1.partial(1) - dxdx0).abs() < 1e-7 * dxdx0.abs(),
            "{} vs {dxdx0}",
            x1.partial(1)
        );
        // The values are those of the f64 solve when the partials are ignored.
        let plain = solve(
            &Linear,
            &(),
            &[p],
            &[x0],
            0.0,
            1.0,
            &opts.clone().error_norm(ErrorNorm::ValuesOnly),
        )
        .unwrap();
        let dual_values = solve(
            &Linear,
            &(),
            &pd,
            &xd,
            0.0,
            1.0,
            &opts.error_norm(ErrorNorm::ValuesOnly),
        )
        .unwrap();
        assert_eq!(plain.final_state()[0], dual_values.final_state()[0].value());
    }

    #[test]
    fn the_partials_norm_resolves_a_sensitivity_that_the_values_do_not_see() {
        // x' = −x + a sin(w t), a = 0: the value decays smoothly, its
        // sensitivity to a oscillates with w = 20.
        type D1 = DualSVec64<1>;
        let w = 20.0f64;
        let p = [D1::with_partials(0.0, &[1.0]), D1::constant(w)];
        let x0 = [D1::constant(1.0)];
        let opts = Options::default().rtol(1e-6).atol(1e-8);
        let with = solve(&Forced, &(), &p, &x0, 0.0, 3.0, &opts).unwrap();
        let values = solve(
            &Forced,
            &(),
            &p,
            &x0,
            0.0,
            3.0,
            &opts.clone().error_norm(ErrorNorm::ValuesOnly),
        )
        .unwrap();
        let t = 3.0f64;
        let exact = ((w * t).sin() - w * (w * t).cos() + w * (-t).exp()) / (1.0 + w * w);
        let err_with = (with.final_state()[0].partial(0) - exact).abs();
        let err_values = (values.final_state()[0].partial(0) - exact).abs();
        let (sw, sv) = (with.stats().accepted_steps, values.stats().accepted_steps);
        assert!(sw >= sv, "with partials {sw} steps, values only {sv}");
        assert!(
            sw > 3 * sv,
            "the sensitivity needs many more steps: {sw} vs {sv}"
        );
        assert!(
            err_with < 1e-6,
            "with partials: gradient error {err_with:e}"
        );
        assert!(
            err_values > 10.0 * err_with,
            "values only: {err_values:e} vs {err_with:e}"
        );
        // The values are accurate either way.
        let value = (-t).exp();
        assert!((with.final_state()[0].value() - value).abs() < 1e-6);
        assert!((values.final_state()[0].value() - value).abs() < 1e-6);
    }

    #[test]
    fn a_nan_derivative_is_reported_with_its_time_and_state() {
        match solve(
            &Blowup,
            &(),
            &[],
            &[1.0, 0.0],
            0.0,
            1.0,
            &Options::default(),
        ) {
            Err(SimError::NonFinite { t, variable }) => {
                assert_eq!(variable, "b");
                assert!((t - 0.5).abs() < 1e-6, "t = {t}");
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        // RK4 reports it at the first stage past 0.5.
        match solve(
            &Blowup,
            &(),
            &[],
            &[1.0, 0.0],
            0.0,
            1.0,
            &Options::default().solver(Solver::Rk4 { dt: 0.1 }),
        ) {
            Err(SimError::NonFinite { t, variable: "b" }) => {
                assert!(t > 0.5 && t <= 0.6, "t = {t}")
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
    }

    #[test]
    fn a_non_finite_initial_value_or_parameter_is_refused_by_name() {
        // x' = ±1 never reads x: a NaN start would run to the end.
        let e = solve(
            &Kinked,
            &(),
            &[],
            &[f64::NAN],
            0.0,
            1.0,
            &Options::default(),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "the initial value of state `x` is NaN; it must be finite"
        );
        let e = solve(
            &Linear,
            &(),
            &[f64::INFINITY],
            &[0.0],
            0.0,
            1.0,
            &Options::default(),
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "the parameter `p` is inf; it must be finite");
    }

    #[test]
    fn a_model_error_is_reported_with_its_time() {
        match solve(&Failing, &(), &[], &[0.0], 0.0, 1.0, &Options::default()) {
            Err(SimError::Model {
                t,
                source: ModelError::Evaluation { message },
            }) => {
                assert!((t - 0.5).abs() < 1e-6, "t = {t}");
                assert_eq!(message, "t past 0.5");
            }
            other => panic!("expected a model error, got {other:?}"),
        }
    }

    #[test]
    fn max_steps_is_an_error_with_the_time_reached() {
        let opts = Options::default().max_steps(10);
        match solve(
            &Oscillator,
            &(),
            &[1.0, 1.0],
            &[1.0, 0.0],
            0.0,
            100.0,
            &opts,
        ) {
            Err(SimError::MaxSteps { t, steps, stiff }) => {
                assert_eq!((steps, stiff), (10, false));
                assert!(t > 0.0 && t < 100.0);
            }
            other => panic!("expected MaxSteps, got {other:?}"),
        }
        let opts = Options::default()
            .max_steps(5)
            .solver(Solver::Rk4 { dt: 0.1 });
        assert!(matches!(
            solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 1.0, &opts),
            Err(SimError::MaxSteps { steps: 5, .. })
        ));
    }

    #[test]
    fn wrong_sizes_and_bad_options_are_rejected_before_any_evaluation() {
        let o = Options::default();
        let long = solve(&Linear, &(), &[-1.0], &[0.0, 1.0], 0.0, 1.0, &o).unwrap_err();
        assert_eq!(
            long.to_string(),
            "invalid input: the initial state has 2 entries; model Linear has 1 states (x)"
        );
        assert_eq!(
            solve(&Linear, &(), &[], &[0.0], 0.0, 1.0, &o),
            Err(SimError::Setup(SetupError::ParameterLength {
                model: "Linear",
                given: 0,
                parameters: 1
            }))
        );
        assert_eq!(
            solve(&Linear, &(), &[-1.0], &[0.0], 1.0, 0.0, &o),
            Err(SimError::Options(OptionsError::SpanNotIncreasing {
                t0: 1.0,
                t1: 0.0
            }))
        );
        let mut per_state = o.clone();
        per_state.atol = Tolerance::PerState(vec![1.0, 2.0]);
        assert!(matches!(
            solve(&Linear, &(), &[-1.0], &[0.0], 0.0, 1.0, &per_state),
            Err(SimError::Options(OptionsError::AtolLength { given: 2, .. }))
        ));
    }

    #[test]
    fn a_step_that_cannot_shrink_further_is_an_underflow() {
        // x' = x², x(0) = 1 blows up at t = 1.
        match solve(&Riccati, &(), &[], &[1.0], 0.0, 2.0, &Options::default()) {
            Err(SimError::StepSizeUnderflow {
                t,
                h,
                partial: None,
            }) => {
                assert!((t - 1.0).abs() < 1e-4, "t = {t}");
                assert!(h < min_step(t, 2.0), "h = {h:e}");
            }
            other => panic!("expected an underflow near t = 1, got {other:?}"),
        }
    }
}
