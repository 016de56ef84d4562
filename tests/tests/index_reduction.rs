//! Higher-index models through the whole pipeline: Pantelides' index
//! reduction, symbolic differentiation, dummy-derivative state selection,
//! and time events from `if` conditions on `time`.

use modia_runtime::{BlockKind, Model, Options, Simulation, model};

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
