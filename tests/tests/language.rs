//! Conveniences a Modelica user types without thinking (issue 15, item 5):
//! `^` binds tighter than `*`, `/` and unary minus, `log` is the natural
//! logarithm, and `der()` of an expression is differentiated symbolically.
//! Each against its closed form. And units (issue 15, item 3): checked at
//! compile time, reported by the solution and in its CSV header, and
//! without effect on the numbers.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::library::electrical::{Capacitor, Ground, Resistor};
use modia_runtime::{CheckpointMse, Method, Model, Options, Simulation, StateStart, Wrt, model};

model! {
    /// A mass whose momentum `m·v` the force changes, with `m(t) = m0 +
    /// r·t` growing: `der(m·v) = F`, so `m·v = m0·v0 + F·t`.
    pub model Accreting {
        param m0 = 2.0, r = 0.5, F = 3.0;
        var v(init = 1.0), m;
        equations {
            m = m0 + r * time;
            der(m * v) = F;
        }
    }

    /// `^` and `log` in Modelica's reading.
    pub model Powers {
        param R = 2.0;
        var i(init = 1.5), p, q, s, l;
        equations {
            der(i) = -i;
            p = R * i^2;
            q = -i^2 + 2 * i^-1;
            s = (i + 1)^R / 2;
            l = log(i^3);
        }
    }

    /// An RC discharge with units: `v = e^(-t / (R C))`.
    pub model Discharge {
        param R(unit = "kOhm") = 2.0, C(unit = "mF") = 0.5;
        var v(unit = "V", init = 1.0), i(unit = "mA"), p(unit = "mW");
        equations {
            i = v / R;
            C * der(v) = -i;
            p = v * i;
        }
    }

    /// The same without units.
    pub model DischargeWithoutUnits {
        param R = 2.0, C = 0.5;
        var v(init = 1.0), i, p;
        equations {
            i = v / R;
            C * der(v) = -i;
            p = v * i;
        }
    }

    /// The discharge of a library capacitor, whose pins' variables alias
    /// elimination removes (they keep their units).
    pub model LibraryDischarge {
        R: Resistor(R = 2.0);
        C: Capacitor(C = 0.5, v(init = 1.0));
        ground: Ground;
        connect(C.p, R.p);
        connect(C.n, R.n, ground.p);
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

#[test]
fn der_of_a_product_conserves_what_it_should() {
    let sol = Simulation::new(Accreting)
        .simulate(0.0, 4.0, &tight())
        .unwrap();
    for t in [0.0, 1.0, 2.5, 4.0] {
        let m = 2.0 + 0.5 * t;
        let v = (2.0 * 1.0 + 3.0 * t) / m;
        assert!((sol.at("v", t).unwrap() - v).abs() < 1e-8, "v at {t}");
        assert!((sol.at("m", t).unwrap() - m).abs() < 1e-12, "m at {t}");
    }
}

#[test]
fn powers_bind_tightest_and_log_is_natural() {
    let sol = Simulation::new(Powers)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    for t in [0.0, 0.5, 1.0] {
        let i = sol.at("i", t).unwrap();
        let close = |name: &str, expected: f64| {
            let got = sol.at(name, t).unwrap();
            assert!(
                (got - expected).abs() <= 1e-12 * expected.abs(),
                "{name} at {t}: {got} vs {expected}"
            );
        };
        close("p", 2.0 * i * i);
        close("q", -(i * i) + 2.0 / i);
        close("s", (i + 1.0).powf(2.0) / 2.0);
        close("l", 3.0 * i.ln());
    }
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Accreting, &(), 1);
    vjp_check::check(&Powers, &(), 2);
    vjp_check::check(&SteadySpring, &(), 3);
    vjp_check::check(&Tank, &(), 4);
    vjp_check::check(&Discharge, &(), 5);
}

model! {
    /// A mass on a spring with a damper, pushed by a constant force and
    /// started at rest where the spring holds the force: x = F/k, v = 0.
    /// `n` has neither `init` nor `start`, and no initial equation.
    pub model SteadySpring {
        param m = 2.0, k = 4.0, d = 1.5, F = 3.0;
        var x, v, n;
        equations {
            m * der(v) = F - k * x - d * v;
            der(x) = v;
            der(n) = -n;
        }
        initial equations { der(x) = 0; der(v) = 0; }
    }

    /// A tank filled at the rate q (growing with time) and drained
    /// through k·√h, started full to its steady level (q/k)² at t = 0.
    pub model Tank {
        param A = 2.0, q = 0.3, k = 0.5, ramp = 0.4;
        var h(start = 1.0);
        equations { A * der(h) = q * (1 + ramp * time) - k * sqrt(h); }
        initial equations { der(h) = 0; }
    }

    /// A first-order lag started where its output y = 2·x + 1 is 2.
    pub model LagOutput {
        param T = 0.5, u = 1.0;
        var x, y;
        equations { T * der(x) = u - x; y = 2 * x + 1; }
        initial equations { y = 2.0; }
    }

    /// A lag that starts in its steady state, as a component.
    pub model SteadyLag {
        param T = 1.0, u = 1.0;
        var x;
        equations { T * der(x) = u - x; }
        initial equations { der(x) = 0; }
    }

    /// Two steady lags with different inputs, and one inherited.
    pub model TwoLags {
        extends SteadyLag(u = 3.0);
        a: SteadyLag(u = 2.0);
        b: SteadyLag(T = 0.5, u = -1.0);
        var s;
        equations { s = a.x + b.x; }
    }

    /// `y = x²` made 1 from x = 0, where the Jacobian 2·x vanishes.
    pub model SquareFromZero {
        var x(start = 0.0), y;
        equations { der(x) = -x; y = x * x; }
        initial equations { y = 1.0; }
    }
}

#[test]
fn a_steady_state_start_has_zero_derivatives_and_stays_there() {
    let sim = Simulation::new(SteadySpring);
    let sol = sim.simulate(0.0, 5.0, &tight()).unwrap();
    for name in ["der(x)", "der(v)"] {
        let d = sol.at(name, 0.0).unwrap();
        assert!(d.abs() < 1e-10, "{name} at 0: {d}");
    }
    for t in [0.0, 2.5, 5.0] {
        assert!((sol.at("x", t).unwrap() - 0.75).abs() < 1e-10, "x at {t}");
        assert!(sol.at("v", t).unwrap().abs() < 1e-10, "v at {t}");
    }
    let report = SteadySpring.structure().to_string();
    assert!(
        report.contains(
            "initial equations:\n  [0] der(x) = 0\n  [1] der(v) = 0\ninitial values of the states without init:\n  x: solved from the initial equations, matched to [1] der(v) = 0 (Newton from its start, or 0)\n  v: solved from the initial equations, matched to [0] der(x) = 0 (Newton from its start, or 0)\n  n: starts at 0 (default)\n"
        ),
        "{report}"
    );
    assert_eq!(
        SteadySpring.structure().starts,
        [
            StateStart::Solved { equation: 1 },
            StateStart::Solved { equation: 0 },
            StateStart::Default
        ]
    );
}

#[test]
fn a_nonlinear_initial_equation_is_solved_by_newton_from_start() {
    let sim = Simulation::new(Tank);
    let h0 = sim.initial_state(0.0).unwrap()[0];
    assert!((h0 - 0.36).abs() < 1e-12, "h0 = {h0}");
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    assert!(sol.at("der(h)", 0.0).unwrap().abs() < 1e-10);
    // The inflow grows: the level rises from the steady one.
    assert!(sol.at("h", 1.0).unwrap() > 0.36);
    // A start where the Jacobian is singular is an error naming the point.
    let err = Simulation::new(SquareFromZero)
        .simulate(0.0, 1.0, &tight())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("the initial equations (y = 1) have a singular Jacobian in the states x at x = 0: they do not determine `x` there"),
        "{err}"
    );
    // A negative inflow has no level to settle at: an error at t0, never a silent start.
    let mut dry = Simulation::new(Tank);
    dry.set("q", -0.3).unwrap();
    let err = dry.simulate(0.0, 1.0, &tight()).unwrap_err().to_string();
    assert!(
        err.contains("the initial equations (der(h) = 0) did not converge for the states h"),
        "{err}"
    );
}

#[test]
fn an_initial_equation_on_an_algebraic_variable_fixes_the_state_it_comes_from() {
    let sol = Simulation::new(LagOutput)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    for t in [0.0, 0.3, 1.0] {
        let x = 1.0 - 0.5 * (-t / 0.5f64).exp();
        assert!((sol.at("x", t).unwrap() - x).abs() < 1e-8, "x at {t}");
    }
    assert!((sol.at("y", 0.0).unwrap() - 2.0).abs() < 1e-12);
}

/// The steady level (q/k)² moves with q and k: forward mode and the
/// adjoint include dh0/dq = 2q/k² and dh0/dk = −2q²/k³ (A only changes
/// the dynamics), as central differences of the loss do.
#[test]
fn the_gradient_follows_the_steady_state_through_the_parameters() {
    let times = vec![0.0, 0.5, 1.0, 2.0];
    let loss = CheckpointMse::new(&["h"], times.clone(), vec![vec![0.5]; 4]).unwrap();
    let opts = tight();
    let value = |name: &str, v: f64| {
        let mut sim = Simulation::new(Tank);
        sim.set(name, v).unwrap();
        let prob = sim.problem(0.0, 2.0, &opts).unwrap();
        prob.gradient(&loss, &Wrt::params(&["q"]), Method::Forward { width: 1 })
            .unwrap()
            .value
    };
    let sim = Simulation::new(Tank);
    let prob = sim.problem(0.0, 2.0, &opts).unwrap();
    let wrt = Wrt::params(&["q", "k", "A"]);
    for method in [Method::Forward { width: 4 }, Method::Adjoint] {
        let g = prob.gradient(&loss, &wrt, method).unwrap().gradient;
        for (j, (name, p)) in [("q", 0.3), ("k", 0.5), ("A", 2.0)].into_iter().enumerate() {
            let h = 1e-5 * p;
            let fd = (value(name, p + h) - value(name, p - h)) / (2.0 * h);
            assert!(
                (g[j] - fd).abs() <= 1e-5 * fd.abs(),
                "{method:?}, d/d{name}: {} vs central differences {fd}",
                g[j]
            );
        }
    }
}

/// Each instance of a component brings its initial equations, with its
/// names prefixed, and a base model its own.
#[test]
fn a_component_with_initial_equations_starts_steady_in_each_instance() {
    let sim = Simulation::new(TwoLags);
    assert_eq!(sim.initial_state(0.0).unwrap(), vec![3.0, 2.0, -1.0]);
    assert_eq!(
        TwoLags.structure().initial_equations,
        ["der(x) = 0", "der(a.x) = 0", "der(b.x) = 0"]
    );
}

/// A user function whose name looks like a misspelt built-in (`exp`):
/// defined here, it shadows the stand-in that reports unknown functions
/// (`tests/ui/unknown_function.rs`), so it is called as the user meant.
fn expo<T: modia_runtime::Scalar>(x: T) -> T {
    x * 2.0
}

model! {
    /// `x' = -expo(x) = -2x`.
    pub model OwnExpo {
        var x(init = 1.0);
        equations { der(x) = -expo(x); }
    }
}

#[test]
fn a_user_function_named_like_a_builtin_is_the_users() {
    let sol = Simulation::new(OwnExpo)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    assert!((sol.at("x", 1.0).unwrap() - (-2.0f64).exp()).abs() < 1e-9);
}

#[test]
fn units_change_no_number_and_are_reported_with_the_solution() {
    let sol = Simulation::new(Discharge)
        .simulate(0.0, 2.0, &tight())
        .unwrap();
    let plain = Simulation::new(DischargeWithoutUnits)
        .simulate(0.0, 2.0, &tight())
        .unwrap();
    assert_eq!(sol.names(), plain.names());
    for name in sol.names() {
        assert_eq!(sol[name], plain[name], "{name}");
    }
    assert!((sol.at("v", 2.0).unwrap() - (-2.0f64).exp()).abs() < 1e-8);
    let units: Vec<Option<&str>> = ["v", "i", "p", "der(v)", "R", "C", "t"]
        .iter()
        .map(|n| sol.unit(n))
        .collect();
    assert_eq!(
        units,
        [
            Some("V"),
            Some("mA"),
            Some("mW"),
            Some("V/s"),
            Some("kOhm"),
            Some("mF"),
            None
        ]
    );
    assert_eq!(plain.unit("v"), None);

    // The CSV header: OpenModelica's names row, then the units.
    let dir = std::env::temp_dir().join(format!("modia-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    sol.write_csv(&dir.join("units.csv")).unwrap();
    plain.write_csv(&dir.join("plain.csv")).unwrap();
    let text = std::fs::read_to_string(dir.join("units.csv")).unwrap();
    let without = std::fs::read_to_string(dir.join("plain.csv")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let names: Vec<String> = std::iter::once("time")
        .chain(sol.names().iter().copied())
        .map(|n| format!("\"{n}\""))
        .collect();
    assert_eq!(lines[0], names.join(","));
    let units: Vec<String> = std::iter::once(Some("s"))
        .chain(sol.names().iter().map(|n| sol.unit(n)))
        .map(|u| format!("\"{}\"", u.unwrap_or("")))
        .collect();
    assert_eq!(lines[1], units.join(","));
    assert!(lines[1].starts_with("\"s\",\"V\","), "{}", lines[1]);
    // The rows of numbers are the same; without units there is no units row.
    let plain_lines: Vec<&str> = without.lines().collect();
    assert_eq!(plain_lines[0], lines[0]);
    assert_eq!(plain_lines[1..], lines[2..]);
}

#[test]
fn aliases_of_library_components_keep_their_units() {
    let sol = Simulation::new(LibraryDischarge)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    assert!((sol.at("C.v", 1.0).unwrap() - (-1.0f64).exp()).abs() < 1e-8);
    for (name, unit) in [
        ("C.v", "V"),
        ("C.p.v", "V"),
        ("ground.p.v", "V"),
        ("R.i", "A"),
        ("ground.p.i", "A"),
        ("der(C.v)", "V/s"),
        ("R.R", "Ohm"),
        ("C.C", "F"),
    ] {
        assert_eq!(sol.unit(name), Some(unit), "{name}");
    }
}
