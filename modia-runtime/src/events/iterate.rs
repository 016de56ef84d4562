//! The event iteration at one instant: relations re-evaluated, `when`
//! clauses fired on their rising edges, assignments applied, until nothing
//! changes (Modelica's event iteration, with `pre` the values before each
//! pass).

use super::{Events, Term, continuous_never_here};
use crate::{Model, Scalar, SimError, Slots};
use num_dual::Dual64;

/// Passes of the event iteration at one instant before it is an error.
pub(crate) const MAX_PASSES: usize = 50;

/// What kind of instant an event iteration runs at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Instant {
    /// The start of the solve: `initial()` holds; relations take their
    /// values without firing the clauses that read them.
    Initial,
    /// A state event or a stop during the solve.
    During,
    /// The end of the solve: `terminal()` holds.
    Terminal,
}

/// The clocks of a model at the parameters of a solve: `(start, interval)`
/// of each [`super::Sample`].
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Clocks(pub Vec<(f64, f64)>);

impl Clocks {
    /// Reads the clocks from the observed signals `out` of the model.
    pub(crate) fn read<T: Scalar>(events: &Events, out: &[T]) -> Result<Clocks, SimError> {
        let mut clocks = Vec::with_capacity(events.samples.len());
        for s in events.samples {
            let (start, interval) = (out[s.start].value(), out[s.interval].value());
            if !(interval > 0.0 && interval.is_finite() && start.is_finite()) {
                return Err(crate::SetupError::Clock {
                    clock: s.text,
                    start,
                    interval,
                }
                .into());
            }
            clocks.push((start, interval));
        }
        Ok(Clocks(clocks))
    }

    /// The ticks of every clock in `[t0, t1]`, computed as `start + k·interval`
    /// (the same numbers [`Clocks::ticks`] recognises).
    pub(crate) fn times(&self, t0: f64, t1: f64) -> Vec<f64> {
        let mut times = Vec::new();
        for &(start, interval) in &self.0 {
            let first = ((t0 - start) / interval).ceil().max(0.0) as u64;
            let mut k = first;
            loop {
                let t = start + k as f64 * interval;
                if t > t1 {
                    break;
                }
                if t >= t0 {
                    times.push(t);
                }
                k += 1;
            }
        }
        times
    }

    /// Whether clock `c` ticks at `t`.
    pub(crate) fn ticks(&self, c: usize, t: f64) -> bool {
        let (start, interval) = self.0[c];
        let k = ((t - start) / interval).round();
        k >= 0.0 && (start + k * interval - t).abs() <= 1e-12 * t.abs().max(interval)
    }
}

/// What an event iteration did.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Outcome {
    /// The `when` clauses that fired (indices into [`Events::whens`]), in order.
    pub fired: Vec<usize>,
    /// The relations whose value changed (indices into [`Events::relations`]).
    pub switched: Vec<usize>,
    /// The relations that switched on (false to true) in some pass.
    pub rose: Vec<usize>,
}

impl Outcome {
    /// Whether the event changed nothing.
    pub(crate) fn is_empty(&self) -> bool {
        self.fired.is_empty() && self.switched.is_empty()
    }
}

/// The value of a postfix condition.
fn holds(
    condition: &[Term],
    relation: impl Fn(usize) -> bool,
    clock: impl Fn(usize) -> bool,
    instant: Option<Instant>,
) -> bool {
    let mut stack: Vec<bool> = Vec::with_capacity(4);
    for term in condition {
        let v = match *term {
            Term::Relation(k) => relation(k),
            Term::Sample(c) => clock(c),
            Term::Initial => instant == Some(Instant::Initial),
            Term::Terminal => instant == Some(Instant::Terminal),
            Term::Not => !stack.pop().unwrap_or(false),
            Term::And | Term::Or => {
                let b = stack.pop().unwrap_or(false);
                let a = stack.pop().unwrap_or(false);
                if *term == Term::And { a && b } else { a || b }
            }
        };
        stack.push(v);
    }
    stack.pop().unwrap_or(false)
}

/// The rates `ḋ` of every observed signal at `(t, x)` along the
/// right-hand side there (real parts, one dual evaluation).
fn rates<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    t: f64,
    x: &[T],
) -> Result<Vec<f64>, SimError> {
    let err = |source| SimError::Model { t, source };
    let x_real: Vec<f64> = x.iter().map(Scalar::value).collect();
    let p_real: Vec<Dual64> = p.iter().map(|v| Dual64::from(v.value())).collect();
    let p_f64: Vec<f64> = p.iter().map(Scalar::value).collect();
    let mut f = vec![0.0; x.len()];
    model
        .derivatives(t, &x_real, &p_f64, slots, &mut f)
        .map_err(err)?;
    let x_dot: Vec<Dual64> = x_real
        .iter()
        .zip(&f)
        .map(|(&x, &f)| Dual64::new(x, f))
        .collect();
    let mut out = vec![Dual64::from(0.0); M::VARIABLES.len()];
    model
        .observe(Dual64::new(t, 1.0), &x_dot, &p_real, slots, &mut out)
        .map_err(err)?;
    Ok(out.iter().map(|d| d.eps).collect())
}

/// The pass at whose start the iteration stood where it stands now (the
/// state `x` equal to one of the states `seen` at the start of the passes
/// before), if any: from there the passes would repeat forever.
fn cycle_start<T: Scalar>(seen: &[Vec<f64>], x: &[T]) -> Option<usize> {
    seen.iter()
        .position(|s| s.iter().zip(x).all(|(a, b)| *a == b.value()))
}

/// Runs the event iteration of `model` at time `t` on the state `x` (modes,
/// discrete variables and `reinit`ed states change in place).
///
/// Each pass observes the model at `(t, x)`, evaluates every relation on
/// its difference as it will be an instant `lead` later (`d + ḋ·lead`, with
/// `ḋ` along the right-hand side: a relation whose difference sits at zero
/// to within the resolution of the event takes the value it is heading
/// for, so a ball leaving the floor after its `reinit` is not below it),
/// and fires the clauses whose condition holds with the new
/// values but did not with the values of the pass before (`initial()`,
/// `terminal()` and clock ticks hold in the first pass only); then stores
/// the new modes and the fired clauses' assignments, all computed from that
/// observation. At the initial instant the first pass sets the relations
/// without firing the clauses that read them (their previous value is
/// taken to be the new one). Passes repeat until one changes nothing, at
/// most [`MAX_PASSES`]; then [`SimError::EventIteration`] names what kept
/// changing. A pass that brings the state back to where an earlier pass
/// started would repeat forever, and is an error at once: where only
/// relations switched in the passes of the cycle (the rates on both sides
/// of a relation point back at it, as Coulomb friction `sign(v)` at rest
/// under a force below the friction), that is chattering at this instant,
/// [`SimError::Chattering`] naming the first relation switched on; where
/// clauses fired, [`SimError::EventIteration`] names the relations and
/// clauses of the cycle. Decisions are taken on the real parts, so in dual
/// numbers the same passes carry the derivatives.
#[allow(clippy::too_many_arguments)]
pub(crate) fn iterate<M: Model, S: Slots, T: Scalar>(
    model: &M,
    slots: &S,
    p: &[T],
    t: T,
    x: &mut [T],
    instant: Instant,
    clocks: &Clocks,
    lead: f64,
    out: &mut Vec<T>,
) -> Result<Outcome, SimError> {
    continuous_never_here!(M);
    let events = &M::EVENTS;
    let time = t.value();
    out.resize(M::VARIABLES.len(), T::zero());
    let mut outcome = Outcome::default();
    let n_rel = events.relations.len();
    let (mut old, mut new) = (vec![false; n_rel], vec![false; n_rel]);
    let mut assignments: Vec<(usize, T)> = Vec::new();
    // The state at the start of each pass (real parts), to recognise a cycle.
    let mut seen: Vec<Vec<f64>> = Vec::new();
    // How often each relation switched in this iteration.
    let mut switches = vec![0usize; n_rel];
    // What each pass switched and fired, to name the passes of a cycle.
    let mut passes: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for pass in 0..MAX_PASSES {
        seen.push(x.iter().map(Scalar::value).collect());
        model
            .observe(t, x, p, slots, out)
            .map_err(|source| SimError::Model { t: time, source })?;
        let rate = rates(model, slots, p, time, x)?;
        for (k, r) in events.relations.iter().enumerate() {
            old[k] = x[r.mode].value() > 0.5;
            let d = out[r.difference].value();
            new[k] = if r.op.crosses() {
                r.op.holds(d + rate[r.difference] * lead)
            } else {
                r.op.holds(d)
            };
        }
        let first = pass == 0;
        let now = first.then_some(instant);
        if first && instant == Instant::Initial {
            old.copy_from_slice(&new);
        }
        let clock = |c: usize| first && clocks.ticks(c, time);
        assignments.clear();
        let mut fired_now = Vec::new();
        for (w, when) in events.whens.iter().enumerate() {
            // At the start a clause that reads `initial()` was off before
            // (`initial() || c` fires even where `c` holds from the start).
            let before = !(now == Some(Instant::Initial)
                && when.condition.contains(&Term::Initial))
                && holds(when.condition, |k| old[k], |_| false, None);
            let after = holds(when.condition, |k| new[k], clock, now);
            if after && !before {
                fired_now.push(w);
                assignments.extend(when.actions.iter().map(|a| (a.state, out[a.value])));
            }
        }
        let switched: Vec<usize> = (0..n_rel)
            .filter(|&k| {
                let mode = x[events.relations[k].mode].value() > 0.5;
                mode != new[k]
            })
            .collect();
        if switched.is_empty() && fired_now.is_empty() {
            return Ok(outcome);
        }
        for &k in &switched {
            let r = &events.relations[k];
            switches[k] += 1;
            x[r.mode] = T::from(if new[k] { 1.0 } else { 0.0 });
            if !outcome.switched.contains(&k) {
                outcome.switched.push(k);
            }
            if new[k] && !outcome.rose.contains(&k) {
                outcome.rose.push(k);
            }
        }
        for &(state, value) in &assignments {
            x[state] = value;
        }
        outcome.fired.extend(fired_now.iter().copied());
        // The start of this pass itself does not count: a pass that fired
        // clauses without changing the state settles in the next.
        let cycle = cycle_start(&seen[..pass], x);
        passes.push((switched, fired_now));
        let last = pass + 1 == MAX_PASSES;
        if cycle.is_none() && !last {
            continue;
        }
        let named = &passes[cycle.unwrap_or(pass)..];
        if cycle.is_some() && named.iter().all(|(_, fired)| fired.is_empty()) {
            let (switched, _) = &passes[pass];
            let k = switched
                .iter()
                .copied()
                .find(|&k| x[events.relations[k].mode].value() > 0.5)
                .unwrap_or(switched[0]);
            return Err(SimError::Chattering {
                t: time,
                relation: events.relations[k].text,
                switches: switches[k],
                within: lead,
            });
        }
        let mut conditions: Vec<&'static str> = Vec::new();
        for (switched, fired) in named {
            let texts = switched.iter().map(|&k| events.relations[k].text);
            for text in texts.chain(fired.iter().map(|&w| events.whens[w].text)) {
                if !conditions.contains(&text) {
                    conditions.push(text);
                }
            }
        }
        return Err(SimError::EventIteration {
            t: time,
            passes: pass + 1,
            conditions,
        });
    }
    unreachable!("the last pass returns")
}
