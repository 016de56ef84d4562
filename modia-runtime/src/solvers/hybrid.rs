//! What the integrator loop does about a model's events: the initial
//! event, finding the first relation a step changed and retaking the step
//! to that instant, the event itself (with the chattering guard), and the
//! clocks' ticks as stops.

use super::method::Method;
use super::rhs::{Failure, Rhs};
use crate::events::continuous_never_here;
use crate::events::iterate::{Clocks, Instant, Outcome};
use crate::events::jump::{Replay, jump};
use crate::events::locate::{End, first_change};
use crate::trajectory::Event;
use crate::{Model, Scalar, SimError, Slots};

/// Relative resolution in time of a located event: the bracket around a
/// change is at most this times `max(|t|, span)` wide.
pub(crate) const EVENT_RESOLUTION: f64 = 1e-12;

/// Switches of one relation in a row, each within [`CHATTER_WITHIN`] of
/// the previous one (relative to `max(|t|, span)`), that make chattering.
const CHATTER_SWITCHES: usize = 4;

/// See [`CHATTER_SWITCHES`]: a thousand times the event resolution, far
/// above what rounding of a located event can produce and far below any
/// time scale a model resolves.
const CHATTER_WITHIN: f64 = 1e-9;

/// Interior points of each step, evenly spaced, at which the relations
/// that hold at the step's end what they held at its start are looked at
/// on the dense output: a relation may change and change back inside one
/// step (a relation on `time` while the state rests, so that the step
/// grows without bound). A change shorter than a quarter step can still
/// go unseen; `max_step` bounds the steps for such models.
const INTERIOR_POINTS: usize = 3;

/// The event handling of one solve.
pub(crate) struct Hybrid<'a, M, S, T> {
    model: &'a M,
    slots: &'a S,
    p: &'a [T],
    p_real: Vec<f64>,
    clocks: Clocks,
    /// `max(|t0|, |t1|, t1 − t0)`: the time scale of the resolutions.
    scale: f64,
    out: Vec<T>,
    out_real: Vec<f64>,
    x_real: Vec<f64>,
    /// The relations located by their crossings (the others are judged at
    /// events only), fixed for the model.
    crossing: Vec<usize>,
    /// A state on the dense output, reused by every step's checks.
    x_dense: Vec<T>,
    /// Per relation: the time it last switched on, and how many times in a
    /// row it did so within the chattering interval.
    switched_on: Vec<(f64, usize)>,
}

impl<'a, M: Model, S: Slots, T: Scalar> Hybrid<'a, M, S, T> {
    /// The events of `model` over `[t0, t1]`, or `None` for a model without.
    pub(crate) fn new(model: &'a M, slots: &'a S, p: &'a [T], t0: f64, t1: f64) -> Option<Self> {
        if M::EVENTS.is_empty() {
            return None;
        }
        Some(Hybrid {
            model,
            slots,
            p,
            p_real: p.iter().map(Scalar::value).collect(),
            clocks: Clocks::default(),
            scale: t0.abs().max(t1.abs()).max(t1 - t0),
            out: Vec::new(),
            out_real: vec![0.0; M::VARIABLES.len()],
            x_real: Vec::new(),
            crossing: (M::EVENTS.relations.iter().enumerate())
                .filter(|(_, r)| r.op.crosses())
                .map(|(k, _)| k)
                .collect(),
            x_dense: Vec::new(),
            switched_on: vec![(f64::NEG_INFINITY, 0); M::EVENTS.relations.len()],
        })
    }

    /// The initial event at `t0` on the initial state `y` (relations take
    /// their values, `when initial()` clauses fire); reads the clocks and
    /// returns their ticks in `[t0, t1]`, which the solve must stop at.
    pub(crate) fn start(
        &mut self,
        t0: f64,
        t1: f64,
        y: &mut [T],
    ) -> Result<(Vec<f64>, Option<Event<T>>), SimError> {
        continuous_never_here!(M);
        self.out.resize(M::VARIABLES.len(), T::zero());
        self.model
            .observe(T::from(t0), y, self.p, self.slots, &mut self.out)
            .map_err(|source| SimError::Model { t: t0, source })?;
        self.clocks = Clocks::read(&M::EVENTS, &self.out)?;
        let event = self.event(t0, y, None, Instant::Initial)?;
        Ok((self.clocks.times(t0, t1), event))
    }

    /// The event at `t` on the state `y` (left value in, right value out):
    /// `trigger` is the relation whose crossing was located there, `None`
    /// at a stop. Returns what happened, or `None` if nothing changed.
    pub(crate) fn event(
        &mut self,
        t: f64,
        y: &mut [T],
        trigger: Option<usize>,
        instant: Instant,
    ) -> Result<Option<Event<T>>, SimError> {
        continuous_never_here!(M);
        let left = y.to_vec();
        let replay = self.replay(instant);
        let outcome = jump(
            self.model,
            self.slots,
            self.p,
            t,
            y,
            trigger,
            &replay,
            &mut self.out,
        )?;
        if outcome.is_empty() {
            return Ok(None);
        }
        self.guard_chattering(t, &outcome)?;
        let events = &M::EVENTS;
        Ok(Some(Event {
            t,
            trigger,
            fired: outcome
                .fired
                .iter()
                .map(|&w| events.whens[w].text)
                .collect(),
            switched: outcome
                .switched
                .iter()
                .map(|&k| events.relations[k].text)
                .collect(),
            left,
            right: y.to_vec(),
        }))
    }

    /// How far ahead relations are judged at an event and after it: twice
    /// the resolution of a located event.
    fn lead(&self) -> f64 {
        2.0 * EVENT_RESOLUTION * self.scale
    }

    /// What re-running an event at an `instant` of this solve needs.
    pub(crate) fn replay(&self, instant: Instant) -> Replay {
        Replay {
            instant,
            clocks: self.clocks.clone(),
            lead: self.lead(),
        }
    }

    /// The terminal event at `t1`, if a clause reads `terminal()`.
    pub(crate) fn terminal(&mut self, t1: f64, y: &mut [T]) -> Result<Option<Event<T>>, SimError> {
        continuous_never_here!(M);
        let reads = M::EVENTS
            .whens
            .iter()
            .any(|w| w.condition.contains(&crate::events::Term::Terminal));
        if !reads {
            return Ok(None);
        }
        self.event(t1, y, None, Instant::Terminal)
    }

    /// An error if a relation that switched on at `t` has done so again and
    /// again within the chattering interval.
    fn guard_chattering(&mut self, t: f64, outcome: &Outcome) -> Result<(), SimError> {
        let within = CHATTER_WITHIN * self.scale;
        for &k in &outcome.rose {
            let relation = &M::EVENTS.relations[k];
            let (last, count) = &mut self.switched_on[k];
            *count = if t - *last <= within { *count + 1 } else { 0 };
            *last = t;
            if *count + 1 >= CHATTER_SWITCHES {
                return Err(SimError::Chattering {
                    t,
                    relation: relation.text,
                    switches: *count + 1,
                    within,
                });
            }
        }
        Ok(())
    }

    /// The differences of every relation at `(t, x)`, in `out_real`.
    fn differences(&mut self, t: f64, x: &[T]) -> Result<(), SimError> {
        self.x_real.clear();
        self.x_real.extend(x.iter().map(Scalar::value));
        self.model
            .observe(
                t,
                &self.x_real,
                &self.p_real,
                self.slots,
                &mut self.out_real,
            )
            .map_err(|source| SimError::Model { t, source })
    }

    /// Checks the accepted step from `(t, y)` of size `h` (into `y_new`)
    /// for relations it changed; if one did, retakes the step to the first
    /// change and returns the relation and the new step size (`h` itself
    /// when the change is at the step's end).
    pub(crate) fn retake<Me: Method<T>>(
        &mut self,
        method: &mut Me,
        rhs: &mut Rhs<'_, M, S, T>,
        t: f64,
        h: f64,
        y: &[T],
        y_new: &mut [T],
    ) -> Result<Option<(usize, f64)>, SimError> {
        continuous_never_here!(M);
        let Some((k, theta, theta_seen)) = self.first_change(method, t, h, y, y_new)? else {
            return Ok(None);
        };
        if theta >= 1.0 {
            return Ok(Some((k, h)));
        }
        let h_event = theta * h;
        method
            .step(rhs, t, h_event, t + h_event, y, y_new, None)
            .map_err(Failure::into_error::<M>)?;
        let settled = self.settle(method, rhs, k, t, (h_event, theta_seen * h), y, y_new)?;
        Ok(Some((k, settled)))
    }

    /// The relations whose value at the end of the accepted step from
    /// `(t, y)` to `(t + h, y_new)`, or else at one of its
    /// [`INTERIOR_POINTS`] on the dense output, differs from what its mode
    /// says: each with the first such point (its step fraction and
    /// difference).
    fn changes<Me: Method<T>>(
        &mut self,
        method: &Me,
        t: f64,
        h: f64,
        y: &[T],
        y_new: &[T],
    ) -> Result<Vec<(usize, End)>, SimError> {
        let relations = M::EVENTS.relations;
        let mut changed: Vec<(usize, End)> = Vec::new();
        let mut x = std::mem::take(&mut self.x_dense);
        x.resize(y.len(), T::zero());
        for i in 1..=INTERIOR_POINTS + 1 {
            let theta = i as f64 / (INTERIOR_POINTS + 1) as f64;
            if i <= INTERIOR_POINTS {
                method.interpolate(theta, h, y, y_new, &mut x);
                self.differences(t + theta * h, &x)?;
            } else {
                self.differences(t + h, y_new)?;
            }
            for &k in &self.crossing {
                let r = &relations[k];
                let difference = self.out_real[r.difference];
                let differs = r.op.holds(difference) != (y[r.mode].value() > 0.5);
                if differs && changed.iter().all(|&(j, _)| j != k) {
                    changed.push((k, End { theta, difference }));
                }
            }
        }
        self.x_dense = x;
        Ok(changed)
    }

    /// The relation whose value changed first inside the accepted step from
    /// `(t, y)` to `(t + h, y_new)`, the fraction of the step where it did
    /// (on the method's dense output, to the event resolution) and the
    /// fraction where the change was seen (see [`Hybrid::changes`]), or
    /// `None` if every relation holds what its mode says there.
    fn first_change<Me: Method<T>>(
        &mut self,
        method: &Me,
        t: f64,
        h: f64,
        y: &[T],
        y_new: &[T],
    ) -> Result<Option<(usize, f64, f64)>, SimError> {
        let relations = M::EVENTS.relations;
        let changed = self.changes(method, t, h, y, y_new)?;
        if changed.is_empty() {
            return Ok(None);
        }
        self.differences(t, y)?;
        let at_start: Vec<f64> = changed
            .iter()
            .map(|&(k, _)| self.out_real[relations[k].difference])
            .collect();
        let tol = EVENT_RESOLUTION * self.scale / h;
        let mut x = vec![T::zero(); y.len()];
        let mut first: Option<(usize, f64, f64)> = None;
        let lead = (self.lead() / h).min(1.0);
        for (&(k, hi), &d_start) in changed.iter().zip(&at_start) {
            let r = &relations[k];
            let was = y[r.mode].value() > 0.5;
            let mut lo = End {
                theta: 0.0,
                difference: d_start,
            };
            if r.op.holds(d_start) != was {
                // Left by the last event at zero, heading for its mode's side
                // (see `iterate`): the bracket starts an instant later.
                method.interpolate(lead, h, y, y_new, &mut x);
                self.differences(t + lead * h, &x)?;
                lo = End {
                    theta: lead,
                    difference: self.out_real[r.difference],
                };
                if r.op.holds(lo.difference) != was {
                    return Ok(Some((k, lead, hi.theta)));
                }
            }
            let hi_theta = first.map_or(1.0, |(_, th, _)| th);
            let end = first_change(r.op, was, lo, hi, tol, |theta| {
                method.interpolate(theta, h, y, y_new, &mut x);
                self.differences(t + theta * h, &x)?;
                Ok::<f64, SimError>(self.out_real[r.difference])
            })?;
            if end.theta < hi_theta {
                first = Some((k, end.theta, hi.theta));
            }
        }
        Ok(first)
    }

    /// After the step from `(t, y)` was retaken to the located change of
    /// relation `k` (size `h_event`, into `y_new`): makes sure the retaken
    /// step shows the change, which the dense output only approximates. If
    /// it does not, retakes the step further, by the same root finder on
    /// the retaken steps' differences between `h_event` and the step `h`
    /// to where the change was seen. A change seen at the full step is
    /// shown by it; one seen inside it on the dense output, if the step to
    /// there does not show it either, was not in the steps: the step is
    /// kept at `h_event`, as an ordinary step. Returns the final step size.
    #[allow(clippy::too_many_arguments)]
    fn settle<Me: Method<T>>(
        &mut self,
        method: &mut Me,
        rhs: &mut Rhs<'_, M, S, T>,
        k: usize,
        t: f64,
        (h_event, h): (f64, f64),
        y: &[T],
        y_new: &mut [T],
    ) -> Result<f64, SimError> {
        let r = &M::EVENTS.relations[k];
        let was = y[r.mode].value() > 0.5;
        self.differences(t + h_event, y_new)?;
        let d_event = self.out_real[r.difference];
        if r.op.holds(d_event) != was {
            return Ok(h_event);
        }
        let lo = End {
            theta: h_event / h,
            difference: d_event,
        };
        method
            .step(rhs, t, h, t + h, y, y_new, None)
            .map_err(Failure::into_error::<M>)?;
        self.differences(t + h, y_new)?;
        let hi = End {
            theta: 1.0,
            difference: self.out_real[r.difference],
        };
        if r.op.holds(hi.difference) == was {
            method
                .step(rhs, t, h_event, t + h_event, y, y_new, None)
                .map_err(Failure::into_error::<M>)?;
            return Ok(h_event);
        }
        let tol = EVENT_RESOLUTION * self.scale / h;
        let end = first_change(r.op, was, lo, hi, tol, |theta| {
            method
                .step(rhs, t, theta * h, t + theta * h, y, y_new, None)
                .map_err(Failure::into_error::<M>)?;
            self.differences(t + theta * h, y_new)?;
            Ok::<f64, SimError>(self.out_real[r.difference])
        })?;
        let h_final = end.theta * h;
        method
            .step(rhs, t, h_final, t + h_final, y, y_new, None)
            .map_err(Failure::into_error::<M>)?;
        Ok(h_final)
    }
}

#[cfg(test)]
mod tests {
    use crate::test_models::Ball;
    use crate::{Model, Options, SimError, Solver, solve};

    const G: f64 = 9.81;
    const E: f64 = 0.8;
    const H0: f64 = 1.0;

    /// The closed form: impact `k` (from 1) at `T_k`, and the speed just
    /// after it.
    fn impacts(count: usize) -> Vec<(f64, f64)> {
        let t1 = (2.0 * H0 / G).sqrt();
        let v1 = G * t1;
        let mut out = vec![(t1, E * v1)];
        for k in 1..count {
            let (t, v) = out[k - 1];
            out.push((t + 2.0 * v / G, E * v));
        }
        out
    }

    fn ball(opts: &Options, t1: f64) -> Result<crate::Trajectory<f64>, SimError> {
        let mut p = [0.0; 3];
        Ball.resolve_parameters(&[None; 3], &mut p);
        let mut x0 = [0.0; 3];
        Ball.initial_state(&p, &mut x0);
        solve(&Ball, &(), &p, &x0, 0.0, t1, opts)
    }

    /// Ten bounces of the ball: every impact time and the speed after it
    /// against the closed form to 1e-9, with each solver; the apex between
    /// two impacts (from the dense output) is `h0·e^(2k)`.
    #[test]
    fn a_bouncing_ball_bounces_on_time_with_every_solver() {
        let exact = impacts(10);
        let end = exact[9].0 + 1.5 * exact[9].1 / G;
        for opts in [
            Options::default().rtol(1e-8),
            Options::default().rtol(1e-8).solver(Solver::Rodas4),
            Options::default().solver(Solver::Rk4 { dt: 1e-2 }),
        ] {
            let tr = ball(&opts, end).unwrap();
            let bounces: Vec<_> = tr.events().iter().filter(|e| !e.fired.is_empty()).collect();
            assert_eq!(bounces.len(), 10, "{:?}", opts.solver);
            for (k, (event, &(t, v))) in bounces.iter().zip(&exact).enumerate() {
                assert_eq!(event.fired, ["h < 0"]);
                assert!((event.t - t).abs() < 1e-9, "impact {k}: {} vs {t}", event.t);
                assert!((event.right[1] - v).abs() < 1e-9 * v.max(1.0), "speed {k}");
                assert!((event.right[1] + E * event.left[1]).abs() < 1e-12);
                // Leaving the floor at once, `h < 0` is off again after the event.
                assert_eq!(event.switched, ["h < 0"]);
                assert_eq!(event.right[2], 0.0);
                let apex_t = t + v / G;
                let mut x = [0.0; 3];
                tr.interpolate(apex_t, &mut x).unwrap();
                let apex = H0 * E.powi(2 * (k as i32 + 1));
                assert!((x[0] - apex).abs() < 1e-9, "apex {k}: {} vs {apex}", x[0]);
            }
            assert_eq!(tr.events().len(), 10, "no other events");
        }
    }

    /// Past the Zeno time `t1·(1 + 2e/(1 − e))` the bounces accumulate: the
    /// solve ends in a chattering error naming the relation, just before
    /// that time, instead of hanging or letting the ball fall through.
    #[test]
    fn a_ball_coming_to_rest_is_a_chattering_error() {
        let zeno = (2.0 * H0 / G).sqrt() * (1.0 + 2.0 * E / (1.0 - E));
        for opts in [
            Options::default(),
            Options::default().solver(Solver::Rodas4),
        ] {
            match ball(&opts, 10.0) {
                Err(SimError::Chattering { t, relation, .. }) => {
                    assert_eq!(relation, "h < 0");
                    assert!(t < zeno && zeno - t < 1e-5, "{t} vs {zeno}");
                }
                other => panic!("{:?}: {other:?}", opts.solver),
            }
        }
    }
}

#[cfg(test)]
mod sensitivity_tests {
    use crate::test_models::Ball;
    use crate::{CheckpointMse, Method, Options, Scalar, Simulation, Solver, Wrt};
    use num_dual::DualSVec64;

    /// The closed form of the ball's height at `t`, generic over the number
    /// type: first impact at `√(2h0/g)`, then flights of `2·u_k/g` with
    /// `u_k = e^k·g·t1` the speed after impact `k`.
    fn height<D: Scalar>(e: D, h0: D, g: D, t: f64) -> D {
        let t1 = (h0 * 2.0 / g).sqrt();
        if t < t1.value() {
            return h0 - g * 0.5 * t * t;
        }
        let (mut at, mut u) = (t1, e * g * t1);
        while (at + u * 2.0 / g).value() < t {
            at += u * 2.0 / g;
            u *= e;
        }
        let s = -at + t;
        u * s - g * 0.5 * s * s
    }

    /// The height of the ball at a time between its fifth and sixth
    /// impact, squared, differentiated with respect to the restitution
    /// `e`, the drop height `h0` and `g` across the five events (whose
    /// times move with them), by forward mode and by the adjoint with each
    /// solver, against the derivative of the closed form to 1e-8.
    #[test]
    fn gradients_through_bounces_are_those_of_the_closed_form() {
        let t_star = 3.0;
        let loss = CheckpointMse::new(&["h"], vec![t_star], vec![vec![0.0]]).unwrap();
        let wrt = Wrt::params(&["e", "h0", "g"]);
        let seed = |v: f64, k: usize| {
            let mut d = [0.0; 3];
            d[k] = 1.0;
            DualSVec64::<3>::with_partials(v, &d)
        };
        let h = height(seed(0.8, 0), seed(1.0, 1), seed(9.81, 2), t_star);
        let exact: Vec<f64> = (0..3).map(|k| (h * h).partial(k)).collect();
        let sim = Simulation::new(Ball);
        for opts in [
            Options::default().rtol(1e-10).atol(1e-12),
            Options::default()
                .rtol(1e-10)
                .atol(1e-12)
                .solver(Solver::Rodas4),
            Options::default().solver(Solver::Rk4 { dt: 1e-3 }),
        ] {
            let prob = sim.problem(0.0, 3.2, &opts).unwrap();
            for method in [Method::Forward { width: 4 }, Method::Adjoint] {
                let g = prob.gradient(&loss, &wrt, method).unwrap();
                assert!((g.value - h.value().powi(2)).abs() < 1e-10);
                for (k, (a, b)) in g.gradient.iter().zip(&exact).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-8 * b.abs(),
                        "{:?} {method:?} direction {k}: {a} vs {b}",
                        opts.solver
                    );
                }
            }
        }
    }
}
