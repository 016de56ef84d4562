//! Conveniences a Modelica user types without thinking (issue 15, item 5):
//! `^` binds tighter than `*`, `/` and unary minus, `log` is the natural
//! logarithm, and `der()` of an expression is differentiated symbolically.
//! Each against its closed form.

#[path = "common/vjp_check.rs"]
mod vjp_check;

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
    let sol = Simulation::new(OwnExpo).simulate(0.0, 1.0, &tight()).unwrap();
    assert!((sol.at("x", 1.0).unwrap() - (-2.0f64).exp()).abs() < 1e-9);
}
