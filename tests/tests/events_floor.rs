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

/// What a simulation of a model with one rounded call must show.
struct Steps<'a> {
    /// The end of the simulation.
    t1: f64,
    /// The discrete state of the call (`$floor[x]`).
    state: &'a str,
    /// Each located event: its exact time, the integer before and after.
    jumps: &'a [(f64, f64, f64)],
    /// The signal equal to the call, and its values at some times.
    signal: (&'a str, &'a [(f64, f64)]),
    /// The state integrating the call, and its value at `t1`.
    integral: (&'a str, f64),
}

/// Simulates `model` with every solver and checks `want`: the event times
/// to 1e-11 (events are located to 1e-12 of the span and judged a lead of
/// twice that later), the integers on both sides and the signal exactly,
/// the integral to 1e-10.
fn check_steps<M: Model + Clone + Send + Sync + 'static>(model: M, want: &Steps) {
    let k = M::STATES.iter().position(|s| *s == want.state).unwrap();
    for opts in solvers() {
        let solver = &opts;
        let sol = Simulation::new(model.clone())
            .simulate(0.0, want.t1, &opts)
            .unwrap();
        let located: Vec<(f64, f64, f64)> = (sol.events().iter())
            .filter(|e| e.trigger.is_some())
            .map(|e| (e.t, e.left[k], e.right[k]))
            .collect();
        assert_eq!(located.len(), want.jumps.len(), "{solver:?}: {located:?}");
        for (&(t, left, right), &(exact, before, after)) in located.iter().zip(want.jumps) {
            assert!((t - exact).abs() < 1e-11, "{solver:?}: {t} vs {exact}");
            assert_eq!((left, right), (before, after), "{solver:?} at {t}");
        }
        let (name, values) = want.signal;
        for &(t, v) in values {
            assert_eq!(sol.at(name, t).unwrap(), v, "{solver:?}: {name}({t})");
        }
        let (name, exact) = want.integral;
        let got = *sol[name].last().unwrap();
        assert!((got - exact).abs() < 1e-10, "{solver:?}: {name} = {got}");
    }
}

/// `y = floor(x)` with `x = 0.5 + t` steps to 1, 2, 3 at t = 0.5, 1.5, 2.5,
/// and `z(T) = 0·0.5 + 1·1 + 2·1 + 3·0.7`, the closed form's.
#[test]
fn floor_steps_at_the_integers_and_integrates_exactly() {
    assert!((floor_integral(1.0, 0.5) - 5.1).abs() < 1e-14);
    check_steps(
        Floor,
        &Steps {
            t1: T,
            state: "$floor[x]",
            jumps: &[(0.5, 0.0, 1.0), (1.5, 1.0, 2.0), (2.5, 2.0, 3.0)],
            signal: (
                "y",
                &[(0.0, 0.0), (0.4, 0.0), (1.0, 1.0), (2.0, 2.0), (3.1, 3.0)],
            ),
            integral: ("z", 5.1),
        },
    );
}

/// `floor(x)` of `x = 3 − t`, which starts on an integer and leaves it
/// downwards, is 2 on (0, 1), 1 on (1, 2) and 0 after: the runtime judges
/// `x < $floor[x]` by where `x` is heading, and the clause steps the
/// integer down although `floor(3)` is 3. So `z(2.5) = 2 + 1 + 0`.
#[test]
fn floor_leaving_an_integer_downwards_steps_down_at_once() {
    check_steps(
        Falling,
        &Steps {
            t1: 2.5,
            state: "$floor[x]",
            jumps: &[(1.0, 2.0, 1.0), (2.0, 1.0, 0.0)],
            signal: ("y", &[(0.0, 2.0), (0.5, 2.0), (1.5, 1.0), (2.4, 0.0)]),
            integral: ("z", 3.0),
        },
    );
}

/// `c = ceil(u)` with `u = 3.5 − t` steps down to 3, 2, 1 at t = 0.5, 1.5,
/// 2.5 (there `u` is an integer, and `ceil(u) = u`), and
/// `w(T) = 4·0.5 + 3·1 + 2·1 + 1·0.7`, the closed form's.
#[test]
fn ceil_steps_at_the_integers_and_integrates_exactly() {
    assert!((ceil_integral(1.0, 3.5) - 7.7).abs() < 1e-14);
    check_steps(
        Ceil,
        &Steps {
            t1: T,
            state: "$ceil[u]",
            jumps: &[(0.5, 4.0, 3.0), (1.5, 3.0, 2.0), (2.5, 2.0, 1.0)],
            signal: (
                "c",
                &[(0.0, 4.0), (0.4, 4.0), (1.0, 3.0), (2.0, 2.0), (3.1, 1.0)],
            ),
            integral: ("w", 7.7),
        },
    );
}

/// The gradient of `integral(T)` of `model` with respect to the initial
/// value of `state` and the slope `a`, by forward mode and the adjoint,
/// against `exact` (and its value against `value`) to 1e-8.
fn check_gradient<M: Model + Sync>(
    model: M,
    integral: &str,
    state: &str,
    value: f64,
    exact: [f64; 2],
) {
    let opts = Options::default().rtol(1e-10).atol(1e-12);
    let sim = Simulation::new(model);
    let prob = sim.problem(0.0, T, &opts).unwrap();
    let wrt = Wrt::init(&[state]).and(Wrt::params(&["a"]));
    for method in [Method::Forward { width: 2 }, Method::Adjoint] {
        let g = prob
            .gradient(&FinalValue::new(integral), &wrt, method)
            .unwrap();
        assert!((g.value - value).abs() < 1e-10, "{integral}: {}", g.value);
        for (got, want) in g.gradient.iter().zip(exact) {
            assert!(
                (got - want).abs() < 1e-8,
                "{integral}, {method:?}: {got} vs {want}"
            );
        }
    }
}

/// The gradients of the integrals at `T` against the closed forms'
/// (`∂z/∂x0 = 3/a`, `∂z/∂a = (6 − 3x0)/a²`; `∂w/∂u0 = 3/a`,
/// `∂w/∂a = −(3u0 − 6)/a²`): the whole gradient comes from the event times,
/// since `floor` and `ceil` themselves have zero slope.
#[test]
fn gradients_pass_through_the_steps_as_the_closed_form() {
    let (a, x0, u0) = (1.0, 0.5, 3.5);
    check_gradient(
        Floor,
        "z",
        "x",
        floor_integral(a, x0),
        [3.0 / a, (6.0 - 3.0 * x0) / (a * a)],
    );
    check_gradient(
        Ceil,
        "w",
        "u",
        ceil_integral(a, u0),
        [3.0 / a, -(3.0 * u0 - 6.0) / (a * a)],
    );
}
