//! Modia's first-order test models against their analytic solutions, through
//! the whole pipeline: `model!` → generated code → Tsit5 → results by name.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::{Model, Options, SimError, Simulation, model};

model! {
    /// `T*der(x) + x = 2`: relaxes to 2 with time constant T.
    pub model FirstOrder {
        param T = 0.2;
        var x(init = 0.5);
        equations { T * der(x) + x = 2; }
    }

    /// A first-order filter driven by a sine, with an output equation; the
    /// equations are deliberately out of order.
    pub model FirstOrderSine {
        param T = 0.2;
        var u, x(init = 0.3), y;
        equations {
            y = 2 * x;
            T * der(x) + x = u;
            u = sin(time);
        }
    }

    /// `der(x) = p*x + 1`, whose initial value is a parameter; `q`'s default
    /// follows `p`.
    pub model Affine {
        param p = -1.0, x0 = 0.0, q = 2 * p;
        var x(init = x0), z;
        equations { der(x) = p * x + 1; z = q * x; }
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-11).atol(1e-12)
}

#[test]
fn first_order_relaxes_as_the_exponential() {
    let sol = Simulation::new(FirstOrder)
        .simulate(0.0, 5.0, &tight())
        .unwrap();
    let exact = 2.0 - 1.5 * (-25f64).exp();
    assert!(
        (sol.final_state()[0] - exact).abs() < 1e-10,
        "{}",
        sol.final_state()[0]
    );
    assert!((sol.at("x", 0.1).unwrap() - (2.0 - 1.5 * (-0.5f64).exp())).abs() < 1e-9);
}

#[test]
fn sine_driven_filter_and_its_output() {
    let (t_const, x0) = (0.2f64, 0.3f64);
    let sol = Simulation::new(FirstOrderSine)
        .simulate(0.0, 10.0, &tight().saveat_every(0.5))
        .unwrap();
    let exact = |t: f64| {
        let k = 1.0 + t_const * t_const;
        (t.sin() - t_const * t.cos()) / k + (x0 + t_const / k) * (-t / t_const).exp()
    };
    let x10 = sol.at("x", 10.0).unwrap();
    assert!((x10 - exact(10.0)).abs() < 1e-9, "x(10) = {x10}");
    assert!((x10 - (-0.36173731)).abs() < 1e-8);
    assert_eq!(sol.t().len(), 21);
    for (k, &t) in sol.t().iter().enumerate() {
        assert_eq!(sol["y"][k], 2.0 * sol["x"][k], "y = 2x at t = {t}");
        assert!((sol["x"][k] - exact(t)).abs() < 1e-9);
        assert_eq!(sol["u"][k], t.sin());
    }
}

#[test]
fn parameters_and_initial_values_change_at_run_time() {
    let mut sim = Simulation::new(Affine);
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    assert!((sol.final_state()[0] - (1.0 - (-1f64).exp())).abs() < 1e-10);
    assert_eq!(sim.parameters(), vec![-1.0, 0.0, -2.0]);

    sim.set("p", -2.0).unwrap().set("x0", 2.0).unwrap();
    assert_eq!(sim.parameters(), vec![-2.0, 2.0, -4.0], "q = 2p follows p");
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    let exact = 2.0 - 1.5 * (1.0 - (-2f64).exp());
    assert!(
        (sol.final_state()[0] - exact).abs() < 1e-10,
        "{}",
        sol.final_state()[0]
    );
    assert!((sol["z"].last().unwrap() - (-4.0 * exact)).abs() < 1e-9);

    // An initial value set by name overrides the `init` expression.
    sim.set_init("x", 0.0).unwrap();
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    assert!((sol.final_state()[0] - 0.5 * (1.0 - (-2f64).exp())).abs() < 1e-10);
}

#[test]
fn unknown_names_list_the_valid_ones() {
    let mut sim = Simulation::new(Affine);
    let err = sim.set("pp", 1.0).err().unwrap();
    assert_eq!(
        err,
        SimError::UnknownName {
            kind: "parameter",
            name: "pp".into(),
            valid: vec!["p", "x0", "q"]
        }
    );
    assert!(err.to_string().contains("p, x0, q"), "{err}");
    let sol = sim.simulate(0.0, 1.0, &Options::default()).unwrap();
    assert!(sol.get("w").is_none());
    assert!(matches!(
        sol.at("w", 0.5),
        Err(SimError::UnknownName {
            kind: "variable",
            ..
        })
    ));
}

#[test]
fn generated_model_reports_names_structure_and_source() {
    assert_eq!(FirstOrderSine::STATES, &["x"]);
    assert_eq!(FirstOrderSine::PARAMETERS, &["T"]);
    assert_eq!(FirstOrderSine::VARIABLES, &["x", "u", "y", "der(x)"]);
    let s = FirstOrderSine.structure();
    assert_eq!(s.states, &["x"]);
    let solved: Vec<_> = s.equations.iter().map(|e| (e.text, e.solved_for)).collect();
    assert_eq!(
        solved,
        [
            ("y = 2 * x", "y"),
            ("T * der(x) + x = u", "der(x)"),
            ("u = sin(time)", "u")
        ]
    );
    // u is computed before der(x), which needs it.
    let order: Vec<usize> = s.blocks.iter().map(|b| b.equations[0]).collect();
    assert!(order.iter().position(|&e| e == 2) < order.iter().position(|&e| e == 1));
    // The derivative function skips y, which no derivative needs; observe computes it.
    let derivatives = &FirstOrderSine::SOURCE[FirstOrderSine::SOURCE.find("fn derivatives").unwrap()
        ..FirstOrderSine::SOURCE.find("fn derivatives_vjp").unwrap()];
    assert!(
        derivatives.contains("let der_x = (u - x) / T;"),
        "{derivatives}"
    );
    assert!(!derivatives.contains("let y"), "{derivatives}");
    assert!(s.to_string().contains("solve for der(x)"));
}

#[test]
fn derivatives_work_in_dual_numbers() {
    use modia_runtime::num_dual::Dual64;
    // d/dT of der(x) = (u - x)/T is -(u - x)/T².
    let (t, x, tc) = (1.0f64, 0.3f64, 0.2f64);
    let mut dx = [Dual64::from(0.0)];
    FirstOrderSine
        .derivatives(
            Dual64::from(t),
            &[Dual64::from(x)],
            &[Dual64::new(tc, 1.0)],
            &(),
            &mut dx,
        )
        .unwrap();
    assert!((dx[0].eps + (t.sin() - x) / (tc * tc)).abs() < 1e-12);
    let err = FirstOrderSine
        .derivatives(0.0, &[0.0, 1.0], &[0.2], &(), &mut [0.0])
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "the model needs 1 states, but 2 were given"
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&FirstOrder, &(), 1);
    vjp_check::check(&FirstOrderSine, &(), 2);
    vjp_check::check(&Affine, &(), 3);
}
