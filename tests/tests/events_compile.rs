//! What `model!` generates for the event language (issue 12): the
//! discrete states, observed differences and assigned values, and
//! `Model::EVENTS` pointing at them by index. Checked with the generated
//! `derivatives` and `observe` alone, without the runtime's event handling.

use modia_runtime::Model;
use modia_runtime::events::{Assign, Compare, Term};
use modia_runtime::model;

model! {
    /// The bouncing ball of the issue.
    pub model Ball {
        param g = 9.81, e = 0.8;
        var h(init = 1.0), v(init = 0.0);
        equations {
            der(h) = v;
            der(v) = -g;
            when h < 0 { reinit(v, -e * pre(v)); }
        }
    }

    /// A counter on a clock, a relation in an `if` on a variable, `abs`,
    /// and a relation kept literal by `noEvent`.
    pub model Sampled {
        param Ts = 0.1, k = 2.0;
        discrete var n(init = 3.0);
        var x(init = 0.5), y, a, w;
        equations {
            der(x) = if x > 1 { -k } else { k * n };
            y = abs(x - 2);
            w = noEvent(if x > 0 { 1 } else { -1 });
            a = y + n;
            when sample(0, Ts) { n = pre(n) + 1; }
        }
    }

    /// Two masses whose positions a kinked constraint ties together
    /// (`x2 = |x1|`): index reduction differentiates the constraint's `if`
    /// twice, and both derivatives read the one mode.
    pub model Kinked {
        param m1 = 1.0, m2 = 2.0, k = 3.0;
        var x1(init = 0.5), v1(init = 0.0), x2, v2, f;
        equations {
            der(x1) = v1;
            der(x2) = v2;
            m1 * der(v1) = -f - k * x1;
            m2 * der(v2) = f;
            x2 = abs(x1);
        }
    }
}

fn params<M: Model>(m: &M) -> Vec<f64> {
    let mut p = vec![0.0; M::PARAMETERS.len()];
    m.resolve_parameters(&vec![None; M::PARAMETERS.len()], &mut p);
    p
}

fn index(names: &[&str], name: &str) -> usize {
    names
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("`{name}` in {names:?}"))
}

fn observe<M: Model>(m: &M, x: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; M::VARIABLES.len()];
    m.observe(0.0, x, &params(m), &(), &mut out).unwrap();
    out
}

#[test]
fn the_ball_has_one_relation_and_one_reinit_by_index() {
    let ev = Ball::EVENTS;
    assert_eq!(ev.relations.len(), 1);
    let r = ev.relations[0];
    assert_eq!(r.text, "h < 0");
    assert_eq!(r.op, Compare::Lt);
    assert_eq!(Ball::STATES[r.mode], "$mode[h < 0]");
    assert_eq!(Ball::VARIABLES[r.difference], "$difference[h < 0]");
    assert!(ev.samples.is_empty() && ev.discrete.is_empty());
    assert_eq!(ev.whens.len(), 1);
    let w = ev.whens[0];
    assert_eq!(w.text, "h < 0");
    assert_eq!(w.condition, &[Term::Relation(0)]);
    let [Assign { state, value }] = w.actions else {
        panic!("{:?}", w.actions)
    };
    assert_eq!(Ball::STATES[*state], "v");
    assert_eq!(Ball::VARIABLES[*value], "$value[reinit(v)]");
}

#[test]
fn the_ball_observes_its_difference_and_new_velocity() {
    let (h, v, mode) = (
        index(Ball::STATES, "h"),
        index(Ball::STATES, "v"),
        Ball::EVENTS.relations[0].mode,
    );
    let mut x = vec![0.0; Ball::STATES.len()];
    x[h] = -0.25;
    x[v] = -3.0;
    x[mode] = 1.0;
    let out = observe(&Ball, &x);
    let ev = Ball::EVENTS;
    assert_eq!(out[ev.relations[0].difference], -0.25);
    // reinit(v, -e * pre(v)) with e = 0.8 and v = -3 before the event.
    assert!((out[ev.whens[0].actions[0].value] - 2.4).abs() < 1e-15);
    let mut dx = vec![f64::NAN; Ball::STATES.len()];
    Ball.derivatives(0.0, &x, &params(&Ball), &(), &mut dx)
        .unwrap();
    assert_eq!(dx[h], -3.0);
    assert_eq!(dx[v], -9.81);
    assert_eq!(dx[mode], 0.0, "a mode is constant between events");
}

#[test]
fn the_sampled_model_lists_its_clock_counter_and_relations() {
    let ev = Sampled::EVENTS;
    let texts: Vec<&str> = ev.relations.iter().map(|r| r.text).collect();
    // `x > 1` of the `if`, `x - 2 >= 0` of `abs`; `noEvent` makes none.
    assert_eq!(texts, ["x > 1", "x - 2 >= 0"]);
    assert_eq!(ev.relations[1].op, Compare::Ge);
    assert_eq!(ev.discrete.len(), 1);
    assert_eq!(Sampled::STATES[ev.discrete[0]], "n");
    assert_eq!(ev.samples.len(), 1);
    let s = ev.samples[0];
    assert_eq!(s.text, "sample(0, Ts)");
    assert_eq!(Sampled::VARIABLES[s.start], "$sample[0].start");
    assert_eq!(Sampled::VARIABLES[s.interval], "$sample[0].interval");
    let w = ev.whens[0];
    assert_eq!(w.condition, &[Term::Sample(0)]);
    assert_eq!(Sampled::STATES[w.actions[0].state], "n");
    assert_eq!(Sampled::VARIABLES[w.actions[0].value], "$value[n]");
}

#[test]
fn the_sampled_model_reads_its_modes_and_observes_its_signals() {
    let ev = Sampled::EVENTS;
    let (x, n) = (index(Sampled::STATES, "x"), ev.discrete[0]);
    let (above, positive) = (ev.relations[0].mode, ev.relations[1].mode);
    let var = |name: &str| index(Sampled::VARIABLES, name);
    for (mode_above, mode_positive) in [(1.0, 1.0), (0.0, 0.0), (1.0, 0.0)] {
        // x = 0.5 with the modes set either way: the equations follow the
        // modes, not the values (frozen between events).
        let mut state = vec![0.0; Sampled::STATES.len()];
        state[x] = 0.5;
        state[n] = 3.0;
        state[above] = mode_above;
        state[positive] = mode_positive;
        let mut dx = vec![f64::NAN; Sampled::STATES.len()];
        Sampled
            .derivatives(0.0, &state, &params(&Sampled), &(), &mut dx)
            .unwrap();
        let expected = if mode_above == 1.0 { -2.0 } else { 2.0 * 3.0 };
        assert_eq!(dx[x], expected);
        for d in [n, above, positive] {
            assert_eq!(dx[d], 0.0, "{} is a discrete state", Sampled::STATES[d]);
        }
        let out = observe(&Sampled, &state);
        // abs(x - 2) as `if x - 2 >= 0 { x - 2 } else { -(x - 2) }`.
        let y = if mode_positive == 1.0 { -1.5 } else { 1.5 };
        assert_eq!(out[var("y")], y);
        assert_eq!(out[var("a")], y + 3.0);
        // noEvent: compared literally.
        assert_eq!(out[var("w")], 1.0);
        assert_eq!(out[ev.relations[0].difference], 0.5 - 1.0);
        assert_eq!(out[ev.relations[1].difference], 0.5 - 2.0);
        assert_eq!(out[ev.samples[0].start], 0.0);
        assert_eq!(out[ev.samples[0].interval], 0.1);
        // n = pre(n) + 1 from n = 3.
        assert_eq!(out[ev.whens[0].actions[0].value], 4.0);
    }
}

#[test]
fn index_reduction_differentiates_through_a_frozen_kink() {
    let ev = Kinked::EVENTS;
    assert_eq!(ev.relations.len(), 1);
    assert_eq!(ev.relations[0].text, "x1 >= 0");
    let mode = ev.relations[0].mode;
    let (x1, v1) = (index(Kinked::STATES, "x1"), index(Kinked::STATES, "v1"));
    // With the mode 1, x2 = x1 and the masses move as one: a1 = -k·x1/(m1 + m2);
    // with 0, x2 = -x1 and a2 = -a1: a1 = -k·x1/(m1 - m2).
    for (m, a1) in [(1.0, -3.0 * 0.5 / 3.0), (0.0, -3.0 * 0.5 / (1.0 - 2.0))] {
        let mut x = vec![0.0; Kinked::STATES.len()];
        x[x1] = 0.5;
        x[v1] = 0.25;
        x[mode] = m;
        let mut dx = vec![f64::NAN; Kinked::STATES.len()];
        Kinked
            .derivatives(0.0, &x, &params(&Kinked), &(), &mut dx)
            .unwrap();
        assert_eq!(dx[x1], 0.25);
        assert!((dx[v1] - a1).abs() < 1e-14, "mode {m}: {} vs {a1}", dx[v1]);
        assert_eq!(dx[mode], 0.0);
    }
}
