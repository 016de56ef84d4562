//! The reference model written in the modeling language (`VehicleReference`)
//! against the spec's right-hand-side vectors and the hand-written model.

mod common;

use common::{assert_close, rhs_vectors};
use gbm_vehicle::VehicleReference;
use modia_runtime::Model;

/// The DSL model's parameters for a vector's torques and a steering angle
/// `delta` reached exactly at t = 1.5 s (the middle of the first pulse,
/// where sin(π/2) = 1), or at t = 0 for a zero angle.
fn setup(delta: f64, t_f: f64, t_r: f64) -> (f64, Vec<f64>) {
    let names = VehicleReference::PARAMETERS;
    let mut given = vec![None; names.len()];
    let mut set = |name: &str, value: f64| {
        given[names
            .iter()
            .position(|n| *n == name)
            .expect("parameter exists")] = Some(value);
    };
    set("delta_max", delta);
    set("T_turn", 1.0);
    set("T_F", t_f);
    set("T_R", t_r);
    let mut p = vec![0.0; names.len()];
    VehicleReference.resolve_parameters(&given, &mut p);
    (if delta == 0.0 { 0.0 } else { 1.5 }, p)
}

fn signal(out: &[f64], name: &str) -> f64 {
    out[VehicleReference::VARIABLES
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("no signal {name}"))]
}

#[test]
fn states_are_in_the_spec_order() {
    assert_eq!(
        VehicleReference::STATES,
        [
            "xdot", "ydot", "psi", "psidot", "x", "y", "omega_F", "omega_R"
        ]
    );
    let (_, p) = setup(0.0, 1000.0, 0.0);
    let mut x0 = [0.0; 8];
    VehicleReference.initial_state(&p, &mut x0);
    assert_eq!(x0, [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 100.0, 100.0]);
}

#[test]
fn generated_derivatives_match_every_vector() {
    for case in rhs_vectors() {
        let (t, p) = setup(case.delta, case.t_f, case.t_r);
        let mut du = [0.0; 8];
        VehicleReference
            .derivatives(t, &case.u, &p, &(), &mut du)
            .unwrap();
        assert_close("du", &case.name, &du, &case.du);

        let mut out = vec![0.0; VehicleReference::VARIABLES.len()];
        VehicleReference
            .observe(t, &case.u, &p, &(), &mut out)
            .unwrap();
        assert_eq!(signal(&out, "delta"), case.delta, "{}", case.name);
        let s = ["s_Fx", "s_Fy", "s_Rx", "s_Ry"].map(|n| signal(&out, n));
        let mu = ["mu_Fx", "mu_Fy", "mu_Rx", "mu_Ry"].map(|n| signal(&out, n));
        let f_xz = ["f_Rz", "f_Fz"].map(|n| signal(&out, n));
        assert_close("s", &case.name, &s, &case.s);
        assert_close("mu", &case.name, &mu, &case.mu);
        assert_close("f_Xz", &case.name, &f_xz, &case.f_xz);
        let ders: Vec<f64> = VehicleReference::STATES
            .iter()
            .map(|n| signal(&out, &format!("der({n})")))
            .collect();
        assert_eq!(ders, du, "{}: observe and derivatives agree", case.name);
    }
}

#[test]
fn the_structure_report_solves_each_dynamics_equation_for_its_derivative() {
    let structure = VehicleReference.structure();
    assert_eq!(structure.states, VehicleReference::STATES);
    let solved = |text: &str| {
        structure
            .equations
            .iter()
            .find(|e| e.text == text)
            .unwrap_or_else(|| panic!("no equation {text}"))
            .solved_for
    };
    assert_eq!(solved("m * der(xdot) = F_X - w * xdot"), "der(xdot)");
    assert_eq!(solved("f_Fz = m * g - f_Rz"), "f_Fz");
    assert_eq!(structure.blocks.len(), structure.equations.len());
    assert!(VehicleReference::SOURCE.contains("fn derivatives"));
}
