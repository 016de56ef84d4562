//! `floor` and `ceil` of variables make events (issue 12): each reads a
//! discrete state that an implicit `when` clause sets at the located
//! crossings of the integers, so the integrals of these step functions are
//! exact, and so are their gradients through the event times.

use modia_runtime::{FinalValue, Method, Model, Options, Simulation, Solver, Wrt, model};

model! {
    /// `x` rises from `x0` with slope `a`; `z` integrates `floor(x)`.
    pub model Floor {
        param a = 1.0, x0 = 0.5;
        var x(init = x0), y, z(init = 0.0);
        equations {
            der(x) = a;
            y = floor(x);
            der(z) = floor(x);
        }
    }

    /// `x` falls from the integer 3: `floor(x)` is 2 from the start on.
    pub model Falling {
        var x(init = 3.0), y, z(init = 0.0);
        equations {
            der(x) = -1;
            y = floor(x);
            der(z) = floor(x);
        }
    }

    /// `u` falls from `u0` with slope `a`; `w` integrates `ceil(u)`.
    pub model Ceil {
        param a = 1.0, u0 = 3.5;
        var u(init = u0), c, w(init = 0.0);
        equations {
            der(u) = -a;
            c = ceil(u);
            der(w) = ceil(u);
        }
    }
}

/// The end of the simulations: the argument ends between its third
/// integer crossing and its fourth.
const T: f64 = 3.2;

/// `Floor`'s `z(T)` for `0 ≤ x0 < 1` and `3 ≤ x0 + a·T < 4`: `floor(x)` is
/// `j` from `t_j = (j − x0)/a` on, so `z = Σ_j (T − t_j) = 3T − (6 − 3x0)/a`.
fn floor_integral(a: f64, x0: f64) -> f64 {
    3.0 * T - (6.0 - 3.0 * x0) / a
}

/// `Ceil`'s `w(T)` for `3 < u0 ≤ 4` and `0 < u0 − a·T ≤ 1`: `ceil(u)` is 4
/// until `u` reaches 3, then one less at each `t_j = (u0 − j)/a`
/// (j = 3, 2, 1), so `w = 4T − Σ_j (T − t_j) = T + (3u0 − 6)/a`.
fn ceil_integral(a: f64, u0: f64) -> f64 {
    T + (3.0 * u0 - 6.0) / a
}

/// The options of every solve here, with each solver.
fn solvers() -> [Options; 3] {
    [
        Options::default().rtol(1e-10).atol(1e-12),
        Options::default()
            .rtol(1e-10)
            .atol(1e-12)
            .solver(Solver::Rodas4),
        Options::default().solver(Solver::Rk4 { dt: 1e-2 }),
    ]
}

/// The located events of a solution (not the initial one): their times,
/// and the value of state `name` on each side.
fn located<M: Model>(sol: &modia_runtime::Solution, name: &str) -> Vec<(f64, f64, f64)> {
    let k = M::STATES.iter().position(|s| *s == name).unwrap();
    sol.events()
        .iter()
        .filter(|e| e.trigger.is_some())
        .map(|e| (e.t, e.left[k], e.right[k]))
        .collect()
}

/// `y = floor(x)` with `x = 0.5 + t` steps to 1, 2, 3 at t = 0.5, 1.5, 2.5
/// (to 1e-11: events are located to 1e-12 of the span, 3.2e-12 here, and
/// judged a lead of twice that later), and
/// `z(T) = 0·0.5 + 1·1 + 2·1 + 3·0.7` to 1e-10, with every solver.
#[test]
fn floor_steps_at_the_integers_and_integrates_exactly() {
    for opts in solvers() {
        let sol = Simulation::new(Floor).simulate(0.0, T, &opts).unwrap();
        let events = located::<Floor>(&sol, "$floor[x]");
        assert_eq!(events.len(), 3, "{:?}: {events:?}", opts.solver);
        for (j, &(t, left, right)) in events.iter().enumerate() {
            let exact = j as f64 + 0.5;
            assert!((t - exact).abs() < 1e-11, "{:?}: {t}", opts.solver);
            assert_eq!((left, right), (j as f64, j as f64 + 1.0));
        }
        for (t, y) in [(0.0, 0.0), (0.4, 0.0), (1.0, 1.0), (2.0, 2.0), (3.1, 3.0)] {
            assert_eq!(sol.at("y", t).unwrap(), y, "y({t})");
        }
        let z = *sol["z"].last().unwrap();
        assert!((z - 5.1).abs() < 1e-10, "{:?}: {z}", opts.solver);
        assert!((z - floor_integral(1.0, 0.5)).abs() < 1e-10);
    }
}

/// `floor(x)` of `x = 3 − t`, which starts on an integer and leaves it
/// downwards, is 2 on (0, 1), 1 on (1, 2) and 0 after: the runtime judges
/// `x < $floor[x]` by where `x` is heading, and the clause steps the
/// integer down although `floor(3)` is 3. So `z(2.5) = 2 + 1 + 0`.
#[test]
fn floor_leaving_an_integer_downwards_steps_down_at_once() {
    for opts in solvers() {
        let sol = Simulation::new(Falling).simulate(0.0, 2.5, &opts).unwrap();
        for (t, y) in [(0.0, 2.0), (0.5, 2.0), (1.5, 1.0), (2.4, 0.0)] {
            assert_eq!(sol.at("y", t).unwrap(), y, "{:?}: y({t})", opts.solver);
        }
        let times: Vec<f64> = located::<Falling>(&sol, "$floor[x]")
            .iter()
            .map(|e| e.0)
            .collect();
        assert_eq!(times.len(), 2, "{:?}: {times:?}", opts.solver);
        for (t, exact) in times.iter().zip([1.0, 2.0]) {
            assert!((t - exact).abs() < 1e-11, "{:?}: {t}", opts.solver);
        }
        let z = *sol["z"].last().unwrap();
        assert!((z - 3.0).abs() < 1e-10, "{:?}: {z}", opts.solver);
    }
}

/// `c = ceil(u)` with `u = 3.5 − t` steps down to 3, 2, 1 at t = 0.5, 1.5,
/// 2.5 (to 1e-11; there `u` is an integer, and `ceil(u) = u`), and
/// `w(T) = 4·0.5 + 3·1 + 2·1 + 1·0.7` to 1e-10, with every solver.
#[test]
fn ceil_steps_at_the_integers_and_integrates_exactly() {
    for opts in solvers() {
        let sol = Simulation::new(Ceil).simulate(0.0, T, &opts).unwrap();
        let events = located::<Ceil>(&sol, "$ceil[u]");
        assert_eq!(events.len(), 3, "{:?}: {events:?}", opts.solver);
        for (j, &(t, left, right)) in events.iter().enumerate() {
            let exact = j as f64 + 0.5;
            assert!((t - exact).abs() < 1e-11, "{:?}: {t}", opts.solver);
            assert_eq!((left, right), (4.0 - j as f64, 3.0 - j as f64));
        }
        for (t, c) in [(0.0, 4.0), (0.4, 4.0), (1.0, 3.0), (2.0, 2.0), (3.1, 1.0)] {
            assert_eq!(sol.at("c", t).unwrap(), c, "c({t})");
        }
        let w = *sol["w"].last().unwrap();
        assert!((w - 7.7).abs() < 1e-10, "{:?}: {w}", opts.solver);
        assert!((w - ceil_integral(1.0, 3.5)).abs() < 1e-10);
    }
}

/// The gradient of the integral at `T` with respect to the slope `a` and
/// the initial value, by forward mode and the adjoint, against the closed
/// form's (`∂z/∂x0 = 3/a`, `∂z/∂a = (6 − 3x0)/a²`; `∂w/∂u0 = 3/a`,
/// `∂w/∂a = −(3u0 − 6)/a²`): the whole gradient comes from the event times,
/// since `floor` and `ceil` themselves have zero slope.
#[test]
fn gradients_pass_through_the_steps_as_the_closed_form() {
    let opts = Options::default().rtol(1e-10).atol(1e-12);
    let (a, start) = (1.0, [0.5, 3.5]);
    let exact = [
        [3.0 / a, (6.0 - 3.0 * start[0]) / (a * a)],
        [3.0 / a, -(3.0 * start[1] - 6.0) / (a * a)],
    ];
    let floor = Simulation::new(Floor);
    let ceil = Simulation::new(Ceil);
    for method in [Method::Forward { width: 2 }, Method::Adjoint] {
        let g = floor
            .problem(0.0, T, &opts)
            .unwrap()
            .gradient(
                &FinalValue::new("z"),
                &Wrt::init(&["x"]).and(Wrt::params(&["a"])),
                method,
            )
            .unwrap();
        assert!((g.value - floor_integral(a, start[0])).abs() < 1e-10);
        for (got, want) in g.gradient.iter().zip(exact[0]) {
            assert!(
                (got - want).abs() < 1e-8,
                "floor, {method:?}: {got} vs {want}"
            );
        }
        let g = ceil
            .problem(0.0, T, &opts)
            .unwrap()
            .gradient(
                &FinalValue::new("w"),
                &Wrt::init(&["u"]).and(Wrt::params(&["a"])),
                method,
            )
            .unwrap();
        assert!((g.value - ceil_integral(a, start[1])).abs() < 1e-10);
        for (got, want) in g.gradient.iter().zip(exact[1]) {
            assert!(
                (got - want).abs() < 1e-8,
                "ceil, {method:?}: {got} vs {want}"
            );
        }
    }
}
