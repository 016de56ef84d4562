//! `der(time)` is 1: on its own, inside expressions, and in a constraint
//! that index reduction differentiates.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::{Options, Simulation, model};

model! {
    /// `y = der(time)` and `z = 2 * der(time) + time`.
    pub model DerTime {
        var x(init = 0.0), y, z;
        equations {
            der(x) = y;
            y = der(time);
            z = 2 * der(time) + time;
        }
    }

    /// `x = sin(time) * der(time)` is a constraint on the state `x`: index
    /// reduction differentiates it to `der(x) = cos(time)`, so `v = cos(time)`.
    pub model DerTimeConstraint {
        var x, v;
        equations {
            der(x) = v;
            x = sin(time) * der(time);
        }
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12).saveat_every(0.5)
}

#[test]
fn der_of_time_is_one() {
    let sol = Simulation::new(DerTime)
        .simulate(0.0, 2.0, &tight())
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        assert_eq!(sol["y"][k], 1.0, "y at t = {t}");
        assert_eq!(sol["z"][k], 2.0 + t, "z at t = {t}");
        assert!((sol["x"][k] - t).abs() < 1e-9, "x at t = {t}");
    }
}

#[test]
fn der_of_time_is_one_after_index_reduction() {
    let sol = Simulation::new(DerTimeConstraint)
        .simulate(0.0, 2.0, &tight())
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        assert!((sol["x"][k] - t.sin()).abs() < 1e-9, "x at t = {t}");
        assert!((sol["v"][k] - t.cos()).abs() < 1e-9, "v at t = {t}");
    }
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&DerTime, &(), 1);
    vjp_check::check(&DerTimeConstraint, &(), 2);
}
