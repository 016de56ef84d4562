//! Higher-index models through the whole pipeline: Pantelides' index
//! reduction, symbolic differentiation, dummy-derivative state selection,
//! and time events from `if` conditions on `time`.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::{
    BlockKind, CheckpointMse, GradientError, Method, Model, ModelError, Options, Scalar, SimError,
    Simulation, Wrt, model,
};

/// The length of `(x, y)`, a user function that index reduction
/// differentiates through its `derivative` rule.
fn len<T: Scalar>(x: T, y: T) -> T {
    (x * x + y * y).sqrt()
}

model! {
    /// Modia's TwoInertiasAndIdealGear: two inertias rigidly coupled by an
    /// ideal gear (index 3), driven by a piecewise torque.
    pub model TwoInertiasAndIdealGear {
        param J1 = 0.0025, J2 = 170, r = 105;
        var phi1, w1, tau1, phi2(init = 0.5), w2(init = 0), tau2;
        equations {
            w1 = der(phi1);
            J1 * der(w1) = (if time < 1 { 1 } else if time < 2 { 0 } else if time < 3 { -1 } else { 0 }) - tau1;
            phi1 = r * phi2;
            r * tau1 = tau2;
            w2 = der(phi2);
            J2 * der(w2) = tau2;
        }
    }

    /// TwoInertiasAndIdealGear with the inits on the fast side: state
    /// selection keeps phi1 and w1 as states.
    pub model GearInitOnPhi1 {
        param J1 = 0.0025, J2 = 170, r = 105, phi1_0 = 52.5;
        var phi1(init = phi1_0), w1(init = 0), tau1, phi2, w2, tau2;
        equations {
            w1 = der(phi1);
            J1 * der(w1) = (if time < 1 { 1 } else if time < 2 { 0 } else if time < 3 { -1 } else { 0 }) - tau1;
            phi1 = r * phi2;
            r * tau1 = tau2;
            w2 = der(phi2);
            J2 * der(w2) = tau2;
        }
    }

    /// A state and its negated alias, each with an `init`: the alias's
    /// init cannot move to the state, which has its own, so it is checked.
    pub model AliasedInits {
        param y0 = -1;
        var x(init = 1), y(init = y0);
        equations {
            der(x) = -x;
            x = -y;
        }
    }

    /// Inits on both sides of the gear: two become states, the other two
    /// are checked against the constraint at run time.
    pub model GearInitOnBoth {
        param J1 = 0.0025, J2 = 170, r = 105, phi1_0 = 52.5, w1_0 = 0;
        var phi1(init = phi1_0), w1(init = w1_0), tau1, phi2(init = 0.5), w2(init = 0), tau2;
        equations {
            w1 = der(phi1);
            J1 * der(w1) = (if time < 1 { 1 } else if time < 2 { 0 } else if time < 3 { -1 } else { 0 }) - tau1;
            phi1 = r * phi2;
            r * tau1 = tau2;
            w2 = der(phi2);
            J2 * der(w2) = tau2;
        }
    }

    /// Index 1: an init on an algebraic variable is checked the same way.
    pub model InitOnAlgebraic {
        param k = 2, y0 = 2;
        var x(init = 1), y(init = y0);
        equations {
            der(x) = -x;
            y = k * x;
        }
    }

    /// A pendulum in Cartesian coordinates with the rod force (index 3).
    pub model CartesianPendulum {
        param L = 1, m = 1, g = 9.81, theta0 = 0.5;
        var x(init = L * sin(theta0)), y(start = -1), vx(init = 0), vy, F;
        equations {
            der(x) = vx;
            der(y) = vy;
            m * der(vx) = -F * x / L;
            m * der(vy) = -F * y / L - m * g;
            x * x + y * y = L * L;
        }
    }

    /// The Cartesian pendulum with its constraint through a user function
    /// (index 3): index reduction differentiates `len` twice by its rule.
    pub model LenPendulum {
        param L = 1, m = 1, g = 9.81, theta0 = 0.5;
        var x(init = L * sin(theta0)), y(start = -1), vx(init = 0), vy, F;
        equations {
            der(x) = vx;
            der(y) = vy;
            m * der(vx) = -F * x / L;
            m * der(vy) = -F * y / L - m * g;
            len(x, y) = L;
        }
    }

    derivative len(x, y) = [x / len(x, y), y / len(x, y)];

    /// The same pendulum by its angle.
    pub model AnglePendulum {
        param L = 1, g = 9.81, theta0 = 0.5;
        var theta(init = theta0), omega(init = 0);
        equations {
            der(theta) = omega;
            der(omega) = -g / L * sin(theta);
        }
    }

    /// Modia's SingularLRRL: a voltage source, L1, R1 ∥ R2, L2 in series,
    /// written flat: the two inductor currents are equal (index 2).
    pub model SingularLRRL {
        param V = 10, L1 = 0.1, R1 = 10, R2 = 20, L2 = 0.2;
        var iL1(init = 0), iL2, vL1, vL2, vR, iR1, iR2;
        equations {
            L1 * der(iL1) = vL1;
            L2 * der(iL2) = vL2;
            V = vL1 + vR + vL2;
            vR = R1 * iR1;
            vR = R2 * iR2;
            iL1 = iR1 + iR2;
            iL2 = iL1;
        }
    }
}

#[test]
fn two_inertias_keep_phi2_and_w2_as_states() {
    let s = TwoInertiasAndIdealGear.structure();
    assert_eq!(s.states, &["phi2", "w2"], "{s}");
    assert_eq!(
        s.dummy_derivatives,
        &["der(phi1)", "der(w1)", "der(der(phi1))", "der(der(phi2))"]
    );
    assert_eq!(s.equations.len(), 10);
    assert_eq!(s.equations[6].derivative_of, Some(2));
    assert_eq!(
        TwoInertiasAndIdealGear.time_events(&[0.0025, 170.0, 105.0]),
        vec![1.0, 2.0, 3.0]
    );
}

#[test]
fn two_inertias_end_where_the_torque_pulses_put_them() {
    let (j1, j2, r) = (0.0025, 170.0, 105.0);
    let sol = Simulation::new(TwoInertiasAndIdealGear)
        .simulate(0.0, 4.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    let phi2 = sol.at("phi2", 4.0).unwrap();
    let w2 = sol.at("w2", 4.0).unwrap();
    let exact = 0.5 + 2.0 * r / (j2 + r * r * j1);
    assert!((phi2 - exact).abs() < 1e-9, "{phi2} vs {exact}");
    assert!(w2.abs() < 1e-12, "{w2}");
    assert!((exact - 1.56295f64).abs() < 1e-5);
    // The dummy states follow the constraint.
    assert!((sol.at("phi1", 4.0).unwrap() - r * phi2).abs() < 1e-9);
}

#[test]
fn the_cartesian_pendulum_agrees_with_the_angle_formulation() {
    let s = CartesianPendulum.structure();
    assert_eq!(s.states, &["x", "vx"], "{s}");
    assert!(
        s.blocks.iter().any(|b| b.kind == BlockKind::Nonlinear),
        "y from x² + y² = L² is a nonlinear block:\n{s}"
    );
    assert!(s.blocks.iter().any(|b| b.kind == BlockKind::Linear), "{s}");
    let opts = Options::default().rtol(1e-12).atol(1e-12).saveat_every(0.1);
    let cart = Simulation::new(CartesianPendulum)
        .simulate(0.0, 10.0, &opts)
        .unwrap();
    let angle = Simulation::new(AnglePendulum)
        .simulate(0.0, 10.0, &opts)
        .unwrap();
    let stats = cart.stats();
    println!(
        "pendulum: {} Newton solves of the y block, {} iterations ({:.2} per solve), {} derivative evaluations",
        stats.newton_solves,
        stats.newton_iterations,
        stats.newton_iterations as f64 / stats.newton_solves as f64,
        stats.derivative_evaluations
    );
    // One solve of the nonlinear block per evaluation of the derivatives.
    assert_eq!(stats.newton_solves, stats.derivative_evaluations as u64);
    assert!(stats.newton_iterations >= stats.newton_solves);
    assert!(
        stats.newton_iterations <= 10 * stats.newton_solves,
        "{stats:?}"
    );
    for (k, &t) in cart.t().iter().enumerate() {
        let (x, y) = (cart["x"][k], cart["y"][k]);
        let theta = x.atan2(-y);
        assert!(
            (theta - angle["theta"][k]).abs() < 1e-6,
            "t = {t}: {theta} vs {}",
            angle["theta"][k]
        );
        assert!((x * x + y * y - 1.0).abs() < 1e-8, "drift at t = {t}");
        // The velocity constraint holds too.
        assert!((x * cart["vx"][k] + y * cart["vy"][k]).abs() < 1e-8);
    }
}

#[test]
fn a_user_function_with_a_derivative_rule_can_be_a_constraint() {
    let s = LenPendulum.structure();
    assert_eq!(s.states, &["x", "vx"], "{s}");
    assert_eq!(
        s.equations
            .iter()
            .filter(|e| e.derivative_of.is_some())
            .count(),
        CartesianPendulum
            .structure()
            .equations
            .iter()
            .filter(|e| e.derivative_of.is_some())
            .count()
    );
    let opts = Options::default().rtol(1e-12).atol(1e-12).saveat_every(0.1);
    let cart = Simulation::new(LenPendulum)
        .simulate(0.0, 10.0, &opts)
        .unwrap();
    let angle = Simulation::new(AnglePendulum)
        .simulate(0.0, 10.0, &opts)
        .unwrap();
    for (k, &t) in cart.t().iter().enumerate() {
        let (x, y) = (cart["x"][k], cart["y"][k]);
        let theta = x.atan2(-y);
        assert!(
            (theta - angle["theta"][k]).abs() < 1e-6,
            "t = {t}: {theta} vs {}",
            angle["theta"][k]
        );
        assert!((len(x, y) - 1.0).abs() < 1e-8, "drift at t = {t}");
        assert!((x * cart["vx"][k] + y * cart["vy"][k]).abs() < 1e-8);
    }
}

#[test]
fn singular_lrrl_has_one_state_and_its_time_constant() {
    let s = SingularLRRL.structure();
    assert_eq!(s.states, &["iL1"], "{s}");
    let sol = Simulation::new(SingularLRRL)
        .simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    let i = sol.at("iL1", 1.0).unwrap();
    // R = R1 ∥ R2 = 20/3 Ω, τ = (L1 + L2)/R = 0.045 s, i∞ = 1.5 A.
    let exact = 1.5 * (1.0 - (-1.0f64 / 0.045).exp());
    assert!((i - exact).abs() < 1e-9, "{i} vs {exact}");
    assert!((i - 1.4999999997).abs() < 1e-9);
    assert_eq!(sol.at("iL2", 1.0).unwrap(), i);
}

#[test]
fn inits_on_phi1_and_w1_make_them_the_states_and_are_honoured() {
    let s = GearInitOnPhi1.structure();
    assert_eq!(s.states, &["phi1", "w1"], "{s}");
    assert_eq!(
        s.dummy_derivatives,
        &["der(phi2)", "der(w2)", "der(der(phi1))", "der(der(phi2))"],
        "{s}"
    );
    let (j1, j2, r) = (0.0025, 170.0, 105.0);
    let sol = Simulation::new(GearInitOnPhi1)
        .simulate(0.0, 4.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    assert_eq!(sol.at("phi1", 0.0).unwrap(), 52.5);
    assert!((sol.at("phi2", 0.0).unwrap() - 0.5).abs() < 1e-15);
    let phi2 = sol.at("phi2", 4.0).unwrap();
    let exact = 0.5 + 2.0 * r / (j2 + r * r * j1);
    assert!((phi2 - exact).abs() < 1e-9, "{phi2} vs {exact}");
    assert!(sol.at("w2", 4.0).unwrap().abs() < 1e-12);
}

#[test]
fn consistent_inits_on_non_states_are_honoured() {
    let s = GearInitOnBoth.structure();
    // Every coordinate has an init: phi2 and w2 stay states (as without
    // inits on phi1 and w1), and the inits of phi1 and w1 are checked.
    assert_eq!(s.states, &["phi2", "w2"], "{s}");
    let opts = Options::default().rtol(1e-10).atol(1e-12);
    let sol = Simulation::new(GearInitOnBoth)
        .simulate(0.0, 4.0, &opts)
        .unwrap();
    assert!((sol.at("phi1", 0.0).unwrap() - 52.5).abs() < 1e-12);
    assert_eq!(sol.at("phi2", 0.0).unwrap(), 0.5);
    let exact = 0.5 + 2.0 * 105.0 / (170.0 + 105.0 * 105.0 * 0.0025);
    assert!((sol.at("phi2", 4.0).unwrap() - exact).abs() < 1e-9);
    // Consistent after a change of both the parameter and the state.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set("phi1_0", 105.0).unwrap();
    sim.set_init("phi2", 1.0).unwrap();
    let sol = sim.simulate(0.0, 1.0, &opts).unwrap();
    assert!((sol.at("phi1", 0.0).unwrap() - 105.0).abs() < 1e-12);
    // The check is relative: rounding in r · phi2 is no inconsistency.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set("r", 1.0 / 3.0)
        .unwrap()
        .set("phi1_0", 0.5 / 3.0)
        .unwrap();
    assert!(sim.simulate(0.0, 0.1, &opts).is_ok());
}

fn inconsistent(err: SimError) -> (f64, &'static str, f64, f64) {
    match err {
        SimError::Model {
            t,
            source:
                ModelError::InconsistentInit {
                    variable,
                    requested,
                    computed,
                },
        } => (t, variable, requested, computed),
        other => panic!("{other}"),
    }
}

#[test]
fn inconsistent_inits_on_non_states_are_errors_naming_the_variable_and_both_values() {
    let opts = Options::default();
    // phi1 = 50 requested, r · phi2 = 52.5 computed.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set("phi1_0", 50.0).unwrap();
    let err = sim.simulate(0.0, 4.0, &opts).unwrap_err();
    let message = err.to_string();
    assert_eq!(inconsistent(err), (0.0, "phi1", 50.0, 52.5));
    assert!(
        message.contains("`phi1`") && message.contains("50") && message.contains("52.5"),
        "{message}"
    );
    assert_eq!(
        message,
        "model evaluation failed at t = 0: inconsistent initial value: `phi1` is not a state; its init requests 50, but the initial states give 52.5"
    );
    // w1 = 1 requested, r · w2 = 0 computed; checked at the start time.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set("w1_0", 1.0).unwrap();
    let err = sim.simulate(0.5, 4.0, &opts).unwrap_err();
    assert_eq!(inconsistent(err), (0.5, "w1", 1.0, 0.0));
    // Overriding the state's initial value alone makes phi1 inconsistent.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set_init("phi2", 1.0).unwrap();
    let err = sim.simulate(0.0, 4.0, &opts).unwrap_err();
    assert_eq!(inconsistent(err), (0.0, "phi1", 52.5, 105.0));
    // Gradients check the same.
    let mut sim = Simulation::new(GearInitOnBoth);
    sim.set("phi1_0", 50.0).unwrap();
    let loss =
        CheckpointMse::new(&[GearInitOnBoth::STATES[0]], vec![1.0], vec![vec![0.5]]).unwrap();
    let wrt = Wrt::params(&["J2"]);
    let gradient = |sim: &Simulation<GearInitOnBoth>| {
        sim.problem(0.0, 1.0, &opts)
            .unwrap()
            .gradient(&loss, &wrt, Method::Auto)
    };
    match gradient(&sim).unwrap_err() {
        GradientError::Sim(e) => assert_eq!(inconsistent(e), (0.0, "phi1", 50.0, 52.5)),
        other => panic!("{other}"),
    }
    assert!(gradient(&Simulation::new(GearInitOnBoth)).is_ok());
}

#[test]
fn an_init_on_an_algebraic_variable_of_an_index_one_model_is_checked() {
    assert_eq!(InitOnAlgebraic.structure().states, &["x"]);
    let opts = Options::default();
    let sol = Simulation::new(InitOnAlgebraic)
        .simulate(0.0, 1.0, &opts)
        .unwrap();
    assert!((sol.at("y", 1.0).unwrap() - 2.0 * (-1.0f64).exp()).abs() < 1e-5);
    let mut sim = Simulation::new(InitOnAlgebraic);
    sim.set("k", 3.0).unwrap();
    let err = sim.simulate(0.0, 1.0, &opts).unwrap_err();
    assert_eq!(inconsistent(err), (0.0, "y", 2.0, 3.0));
    sim.set("y0", 3.0).unwrap();
    assert!(sim.simulate(0.0, 1.0, &opts).is_ok());
    // The generated check is part of the model's source.
    assert!(
        InitOnAlgebraic::SOURCE.contains("fn check_initial"),
        "{}",
        InitOnAlgebraic::SOURCE
    );
}

#[test]
fn an_alias_keeps_an_init_its_representative_has_already_and_it_is_checked() {
    let opts = Options::default();
    let sol = Simulation::new(AliasedInits)
        .simulate(0.0, 1.0, &opts)
        .unwrap();
    assert!((sol.at("y", 1.0).unwrap() + (-1.0f64).exp()).abs() < 1e-6);
    let mut sim = Simulation::new(AliasedInits);
    sim.set("y0", 2.0).unwrap();
    let err = sim.simulate(0.0, 1.0, &opts).unwrap_err();
    assert_eq!(inconsistent(err), (0.0, "y", 2.0, -1.0));
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&TwoInertiasAndIdealGear, &(), 1);
    vjp_check::check(&GearInitOnPhi1, &(), 2);
    vjp_check::check(&AliasedInits, &(), 3);
    vjp_check::check(&GearInitOnBoth, &(), 4);
    vjp_check::check(&InitOnAlgebraic, &(), 5);
    vjp_check::check(&CartesianPendulum, &(), 6);
    vjp_check::check(&LenPendulum, &(), 7);
    vjp_check::check(&AnglePendulum, &(), 8);
    vjp_check::check(&SingularLRRL, &(), 9);
}
