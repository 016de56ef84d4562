//! Simulations with events (issue 12), written in the modeling language and
//! checked against closed forms: the bouncing ball, a clocked counter.

use modia_runtime::{
    CheckpointMse, Method, Model, Options, SimError, Simulation, Solver, Wrt, model,
};

model! {
    /// The bouncing ball of the issue.
    pub model Ball {
        param g = 9.81, e = 0.8, h0 = 1.0;
        var h(init = h0), v(init = 0.0);
        equations {
            der(h) = v;
            der(v) = -g;
            when h < 0 { reinit(v, -e * pre(v)); }
        }
    }

    /// Two clauses that keep firing each other: `a` copies `b` when they
    /// differ, `b` flips when they agree (after `x` passes 1).
    pub model Restless {
        discrete var a(init = 0.0), b(init = 0.0);
        var x(init = 0.0);
        equations {
            der(x) = 1;
            when a - b > 0.5 || b - a > 0.5 { a = pre(b); }
            when x > 1 && a - b < 0.5 && b - a < 0.5 { b = 1 - pre(b); }
        }
    }

    /// Clauses on a relation that holds from the start: only the one that
    /// also reads `initial()` fires, once, at the start (as in Modelica).
    pub model Starts {
        discrete var n(init = 0.0), m(init = 0.0);
        var x(init = 1.0);
        equations {
            der(x) = 1;
            when initial() || x > 0.5 { n = pre(n) + 1; }
            when x > 0.5 { m = pre(m) + 1; }
        }
    }

    /// A square wave from a relation on a function of time: a state event
    /// at each zero of the sine (not a time event: the times are not
    /// written as `time ⋚ p`).
    pub model Square {
        param f = 1.0;
        var x(init = 0.0), u;
        equations {
            u = if sin(2 * 3.141592653589793 * f * time) > 0 { 1 } else { -1 };
            der(x) = u;
        }
    }

    /// Three crossings of one linear ramp, which the solver steps over in
    /// one step: each clause stamps its time; `terminal()` copies `x`.
    pub model Stamps {
        discrete var t1(init = -1.0), t2(init = -1.0), t3(init = -1.0), last(init = -1.0);
        var x(init = 0.0);
        equations {
            der(x) = 2;
            when x > 0.6 { t1 = time; }
            when x > 1.2 { t2 = time; }
            when 1.8 < x { t3 = time; }
            when terminal() { last = x; }
        }
    }

    /// A counter on a clock: `n` counts the ticks of `sample(Ts, Ts)`, and
    /// `x` integrates it (`x' = n`).
    pub model Counter {
        param Ts = 0.1;
        discrete var n(init = 0.0);
        var x(init = 0.0);
        equations {
            der(x) = n;
            when sample(Ts, Ts) { n = pre(n) + 1; }
        }
    }
}

/// The ball's impacts (time, speed after) by the closed form.
fn impacts(g: f64, e: f64, h0: f64, count: usize) -> Vec<(f64, f64)> {
    let t1 = (2.0 * h0 / g).sqrt();
    let mut out = vec![(t1, e * g * t1)];
    for k in 1..count {
        let (t, u) = out[k - 1];
        out.push((t + 2.0 * u / g, e * u));
    }
    out
}

/// Ten bounces of the compiled ball with each solver: impact times and
/// speeds as the closed form's to 1e-9, and the apexes `h0·e^(2k)` from
/// the solution between save points; the compiler's internal signals are
/// not among the results.
#[test]
fn the_compiled_ball_bounces_as_the_closed_form() {
    let exact = impacts(9.81, 0.8, 1.0, 10);
    let end = exact[9].0 + 1.5 * exact[9].1 / 9.81;
    for opts in [
        Options::default().rtol(1e-8),
        Options::default().rtol(1e-8).solver(Solver::Rodas4),
        Options::default().solver(Solver::Rk4 { dt: 1e-2 }),
    ] {
        let sol = Simulation::new(Ball).simulate(0.0, end, &opts).unwrap();
        assert!(
            sol.names().iter().all(|n| !n.starts_with('$')),
            "{:?}",
            sol.names()
        );
        let impacts: Vec<_> = sol
            .events()
            .iter()
            .filter(|e| e.fired == ["h < 0"])
            .collect();
        assert_eq!(impacts.len(), 10, "{:?}", opts);
        for (k, (event, &(t, u))) in impacts.iter().zip(&exact).enumerate() {
            assert!((event.t - t).abs() < 1e-9, "impact {k}");
            assert!((event.right[1] - u).abs() < 1e-9, "speed {k}");
            let apex = sol.at("h", t + u / 9.81).unwrap();
            assert!((apex - 0.64f64.powi(k as i32 + 1)).abs() < 1e-9, "apex {k}");
        }
    }
}

/// The gradient of the height at t = 3 s (after five bounces), squared,
/// with respect to `e`, `h0` and `g` by forward mode and the adjoint,
/// against central differences of the closed form.
#[test]
fn gradients_of_the_compiled_ball_cross_its_bounces() {
    let height = |g: f64, e: f64, h0: f64| {
        let i = impacts(g, e, h0, 8);
        let (at, u) = *i.iter().rev().find(|(t, _)| *t < 3.0).unwrap();
        let s = 3.0 - at;
        (u * s - 0.5 * g * s * s).powi(2)
    };
    let fd = |k: usize| {
        let base = [9.81, 0.8, 1.0];
        let d = 1e-6 * base[k];
        let (mut up, mut down) = (base, base);
        up[k] += d;
        down[k] -= d;
        (height(up[0], up[1], up[2]) - height(down[0], down[1], down[2])) / (2.0 * d)
    };
    let exact = [fd(0), fd(1), fd(2)];
    let loss = CheckpointMse::new(&["h"], vec![3.0], vec![vec![0.0]]).unwrap();
    let sim = Simulation::new(Ball);
    let prob = sim
        .problem(0.0, 3.2, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    for method in [Method::Forward { width: 4 }, Method::Adjoint] {
        let g = prob
            .gradient(&loss, &Wrt::params(&["g", "e", "h0"]), method)
            .unwrap();
        for (a, b) in g.gradient.iter().zip(&exact) {
            assert!((a - b).abs() < 1e-6 * b.abs(), "{method:?}: {a} vs {b}");
        }
    }
}

/// The clocked counter: `n` steps up at every tick `k·Ts`, so
/// `x(t) = Ts·Σ_{k ≤ t/Ts} (t − k·Ts)` exactly, with one event per tick.
#[test]
fn a_clock_ticks_a_counter() {
    let sol = Simulation::new(Counter)
        .simulate(0.0, 1.05, &Options::default())
        .unwrap();
    assert_eq!(sol.events().len(), 10);
    for (k, e) in sol.events().iter().enumerate() {
        assert!((e.t - 0.1 * (k + 1) as f64).abs() < 1e-15);
        assert_eq!(e.right[0] - e.left[0], 1.0);
    }
    let x_exact: f64 = (1..=10).map(|k| 1.05 - 0.1 * k as f64).sum();
    assert!((sol["x"].last().unwrap() - x_exact).abs() < 1e-12);
    assert_eq!(*sol["n"].last().unwrap(), 10.0);
}

/// Clauses that fire each other forever are an error at the event's time
/// that names what kept changing, seen as soon as the passes come back to a
/// state they had left.
#[test]
fn an_event_iteration_that_does_not_settle_is_an_error() {
    match Simulation::new(Restless).simulate(0.0, 2.0, &Options::default()) {
        Err(SimError::EventIteration {
            t,
            passes,
            conditions,
        }) => {
            assert!(
                passes < 10,
                "the cycle of four passes is seen at once: {passes}"
            );
            assert!((t - 1.0).abs() < 1e-11, "{t}");
            assert!(!conditions.is_empty());
            assert!(
                conditions
                    .iter()
                    .all(|c| c.contains("a - b") || c.contains("b - a")),
                "{conditions:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// `when initial() || c` fires at the start even where `c` holds from the
/// start; `when c` does not (no rising edge).
#[test]
fn initial_fires_a_clause_whose_other_condition_holds_from_the_start() {
    let sol = Simulation::new(Starts)
        .simulate(0.0, 1.0, &Options::default())
        .unwrap();
    assert!(sol["n"].iter().all(|&n| n == 1.0), "{:?}", &sol["n"]);
    assert!(sol["m"].iter().all(|&m| m == 0.0), "{:?}", &sol["m"]);
}

/// The square wave integrates exactly: x(2.25) = 0.25, with an event at
/// each half period and every solver.
#[test]
fn a_relation_on_a_function_of_time_switches_at_located_events() {
    for opts in [
        Options::default(),
        Options::default().solver(Solver::Rodas4),
        Options::default().solver(Solver::Rk4 { dt: 0.1 }),
    ] {
        let sol = Simulation::new(Square).simulate(0.0, 2.25, &opts).unwrap();
        // The first event is the start, where the relation takes its value
        // (the sine leaves 0 upwards).
        let times: Vec<f64> = sol.events().iter().map(|e| e.t).collect();
        assert_eq!(times.len(), 5, "{:?}: {times:?}", opts);
        for (k, t) in times.iter().enumerate() {
            assert!((t - 0.5 * k as f64).abs() < 1e-11, "{t}");
        }
        let x = *sol["x"].last().unwrap();
        assert!((x - 0.25).abs() < 1e-10, "{:?}: {x}", opts);
    }
}

/// Three crossings inside what would be one step are found in time order,
/// each at its own time to 1e-12 (x = 2t crosses 0.6, 1.2, 1.8 at 0.3,
/// 0.6, 0.9), with every solver; the terminal clause runs at t1.
#[test]
fn crossings_inside_one_step_are_handled_in_time_order() {
    for opts in [
        Options::default(),
        Options::default().solver(Solver::Rodas4),
        Options::default().solver(Solver::Rk4 { dt: 0.5 }),
    ] {
        let sol = Simulation::new(Stamps).simulate(0.0, 1.0, &opts).unwrap();
        let fin = |name: &str| *sol[name].last().unwrap();
        for (name, t) in [("t1", 0.3), ("t2", 0.6), ("t3", 0.9)] {
            assert!(
                (fin(name) - t).abs() < 1e-12,
                "{:?} {name} = {}",
                opts,
                fin(name)
            );
        }
        let times: Vec<f64> = sol.events().iter().map(|e| e.t).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
        assert_eq!(sol.events().last().unwrap().fired, ["terminal()"]);
        assert!((fin("last") - 2.0).abs() < 1e-12);
    }
}

/// The structure report lists the zero crossings, the `when` clauses with
/// what they assign, the clocks and the discrete variables; `SOURCE` shows
/// the generated crossing function and the events' table.
#[test]
fn the_structure_report_and_source_show_the_events() {
    let ball = Ball.structure().to_string();
    assert!(
        ball.contains(
            "zero crossings (relations frozen between events):\n  [0] h < 0\nwhen clauses:\n  [0] when h < 0: reinit(v, ..)\n"
        ),
        "{ball}"
    );
    assert!(
        !ball.contains("clock") && !ball.contains("discrete"),
        "{ball}"
    );
    let counter = Counter.structure().to_string();
    assert!(
        counter.contains("when clauses:\n  [0] when sample(Ts, Ts): n = ..\nclock: sample(Ts, Ts)\ndiscrete variables: n\n"),
        "{counter}"
    );
    assert!(!counter.contains("zero crossings"), "{counter}");
    assert!(Ball::SOURCE.contains("let difference_h_0 = h;"));
    assert!(Ball::SOURCE.contains("const EVENTS: ::modia_runtime::Events"));
    assert!(Ball::SOURCE.contains("text: \"h < 0\""));
}
