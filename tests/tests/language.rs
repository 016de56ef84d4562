//! Conveniences a Modelica user types without thinking (issue 15, item 5):
//! `^` binds tighter than `*`, `/` and unary minus, `log` is the natural
//! logarithm, and `der()` of an expression is differentiated symbolically.
//! Each against its closed form. And units (issue 15, item 3): checked at
//! compile time, reported by the solution and in its CSV header, and
//! without effect on the numbers.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::library::electrical::{Capacitor, Ground, Resistor};
use modia_runtime::{Options, Simulation, model};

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
    vjp_check::check(&Discharge, &(), 3);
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
