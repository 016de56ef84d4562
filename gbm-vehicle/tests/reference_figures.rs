//! The reference model simulated at tight tolerance against the figures of
//! the spec's independent implementation (§11): the experiment's vehicle
//! built from components, which also equals the flat model.

use gbm_vehicle::components::{ComponentInvariant, ComponentVehicle};
use gbm_vehicle::experiment::{REFERENCE, SPAN, configure, options, run};
use gbm_vehicle::grey_box::{PaperNetwork, SLOT, fitted_theta, paper_network};
use gbm_vehicle::model::VehicleInvariant;
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::ann::{Activation, FixedMlp, Mlp};
use modia_runtime::{Model, Simulation, Slot, Slots, Solution};

#[test]
fn every_maneuver_matches_the_spec_figures() {
    for ((name, maneuver), (ref_name, reference)) in Maneuver::ALL.iter().zip(REFERENCE) {
        assert_eq!(*name, ref_name);
        let sol = run(maneuver, 1e-10, 1e-12, 0.05).unwrap();
        for (t, figures) in [(10.0, reference.at_10), (15.0, reference.at_15)] {
            let got = ["x", "y", "psi"].map(|s| sol.at(s, t).unwrap());
            // The spec prints x, y to 1e-3 m and ψ to 1e-4 rad: agree to the printed digit.
            for (k, tol) in [(0, 5.1e-4), (1, 5.1e-4), (2, 5.1e-5)] {
                assert!(
                    (got[k] - figures[k]).abs() <= tol,
                    "{name} at {t} s: {} = {}, spec {}",
                    ["x", "y", "psi"][k],
                    got[k],
                    figures[k]
                );
            }
        }
    }
}

#[test]
fn p1_reaches_the_spec_lateral_offset_and_speed() {
    let sol = run(&Maneuver::P1, 1e-10, 1e-12, 0.05).unwrap();
    let (k_max, y_max) = sol["y"]
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |best, (k, &y)| {
            if y.abs() > best.1 { (k, y.abs()) } else { best }
        });
    // §11: max |y| = 30.54 m at 6.20 s (on the 0.05 s grid); speed 30.0–40.6 m/s.
    assert!((y_max - 30.54).abs() < 0.005, "max |y| = {y_max}");
    assert!(
        (sol.t()[k_max] - 6.20).abs() < 1e-9,
        "at t = {}",
        sol.t()[k_max]
    );
    let speed: Vec<f64> = sol["chassis.xdot"]
        .iter()
        .zip(&sol["chassis.ydot"])
        .map(|(a, b)| a.hypot(*b))
        .collect();
    let top = speed.iter().cloned().fold(0.0, f64::max);
    assert!((top - 40.6).abs() < 0.05, "top speed {top}");
}

/// Variables of the flat model and the same quantity in the component-built
/// one: the states, the signals at the top level, and one variable of
/// every component.
const SAME: [(&str, &str); 22] = [
    ("xdot", "chassis.xdot"),
    ("ydot", "chassis.ydot"),
    ("psi", "chassis.psi"),
    ("psidot", "chassis.psidot"),
    ("x", "chassis.x"),
    ("y", "chassis.y"),
    ("omega_F", "front.omega"),
    ("omega_R", "rear.omega"),
    ("x", "x"),
    ("y", "y"),
    ("psi", "psi"),
    ("delta", "delta"),
    ("mu_Fx", "mu_Fx"),
    ("mu_Fy", "mu_Fy"),
    ("mu_Rx", "mu_Rx"),
    ("mu_Ry", "rear.load.mu_y"),
    ("f_Rz", "f_Rz"),
    ("f_Fz", "f_Fz"),
    ("A", "load.A"),
    ("f_Fy", "front.f_y"),
    ("s_R", "rear.s"),
    ("F_Y", "chassis.F_Y"),
];

/// The largest difference between the flat solution `a` and the
/// component-built `b` over [`SAME`], relative to each variable's size.
fn largest_difference(a: &Solution, b: &Solution) -> f64 {
    assert_eq!(a.t(), b.t());
    SAME.iter()
        .map(|(flat, parts)| {
            let scale = a[flat].iter().fold(1.0f64, |m, v| m.max(v.abs()));
            a[flat]
                .iter()
                .zip(&b[parts])
                .map(|(p, q)| (p - q).abs() / scale)
                .fold(0.0, f64::max)
        })
        .fold(0.0, f64::max)
}

/// `model` with `slots` and `weights` in its one slot (none for `()`),
/// simulated on `maneuver` at rtol 1e-10.
fn simulate<M: Model + Clone + Send + Sync + 'static, S: Slots + Clone + Send + Sync + 'static>(
    model: M,
    slots: S,
    weights: &[f64],
    maneuver: &Maneuver,
) -> Solution {
    let mut sim = Simulation::with_slots(model, slots).unwrap();
    if !weights.is_empty() {
        sim.set_weights(weights).unwrap();
    }
    configure(&mut sim, maneuver).unwrap();
    sim.simulate(SPAN.0, SPAN.1, &options(maneuver, 1e-10, 1e-12, 0.05))
        .unwrap()
}

#[test]
fn the_component_vehicle_equals_the_flat_one_on_every_maneuver() {
    // The states in the spec's order, and the flat model's parameters first.
    assert_eq!(
        ComponentVehicle::STATES,
        [
            "chassis.xdot",
            "chassis.ydot",
            "chassis.psi",
            "chassis.psidot",
            "chassis.x",
            "chassis.y",
            "front.omega",
            "rear.omega"
        ]
    );
    assert_eq!(
        ComponentVehicle::PARAMETERS[..VehicleReference::PARAMETERS.len()],
        *VehicleReference::PARAMETERS
    );
    let net = || PaperNetwork::new(paper_network(0)).unwrap();
    for (name, maneuver) in Maneuver::ALL {
        let physics = largest_difference(
            &simulate(VehicleReference, (), &[], &maneuver),
            &simulate(ComponentVehicle, (), &[], &maneuver),
        );
        // The paper's network at the fitted weights in the slot.
        let grey = largest_difference(
            &simulate(VehicleReference, (net(),), &fitted_theta(), &maneuver),
            &simulate(ComponentVehicle, (net(),), &fitted_theta(), &maneuver),
        );
        assert!(
            physics <= 1e-12 && grey <= 1e-12,
            "{name}: {physics:e}, {grey:e}"
        );
    }
    let s = ComponentVehicle.structure();
    let slot = s.slot(SLOT).unwrap();
    assert_eq!(slot.outputs, ["load.f_Rz", "load.f_Fz"]);
    assert_eq!(
        slot.inputs,
        [
            "load.h",
            "load.mu_Fx",
            "load.delta",
            "load.mu_Fy",
            "load.l_F",
            "load.m",
            "load.g",
            "load.mu_Rx",
            "load.l_R"
        ]
    );
}

#[test]
fn the_replaced_load_transfer_equals_the_flat_invariant_grey_box() {
    let net = Mlp::new(
        &[9, 10, 10, 1],
        &[Activation::Relu, Activation::Relu, Activation::Identity],
    )
    .unwrap()
    .with_seed(5);
    let theta = net.initial_weights();
    let net = || FixedMlp::<9, 10, 1>::new(net.clone()).unwrap();
    let maneuver = Maneuver::P2;
    let flat = simulate(VehicleInvariant, (net(),), &theta, &maneuver);
    let parts = simulate(ComponentInvariant, (net(),), &theta, &maneuver);
    let d = largest_difference(&flat, &parts);
    assert!(d <= 1e-12, "{d:e}");
    let s = ComponentInvariant.structure();
    assert_eq!(s.slots.len(), 1);
    assert_eq!(s.slot("load.frz").unwrap().outputs, ["load.f_Rz"]);
}

#[test]
fn gradients_through_the_parameters_handed_to_the_components_equal_the_flat_ones() {
    // The components read `chassis.m`, `load.m`, `load.h` ..., whose
    // defaults are the model's `m`, `h`: a gradient with respect to `m`
    // goes through them, as the flat model's does through its own `m`.
    let maneuver = Maneuver::P1;
    let opts = options(&maneuver, 1e-8, 1e-10, 0.05);
    let loss = modia_runtime::CheckpointMse::new(
        &["x", "y", "psi"],
        vec![0.5, 1.0, 1.5, 2.0],
        vec![vec![14.0, 0.1, 0.01]; 4],
    )
    .unwrap();
    let wrt = modia_runtime::Wrt::params(&["m", "h", "I_z", "r_F", "delta_max"]);
    let mut flat = Simulation::new(VehicleReference);
    configure(&mut flat, &maneuver).unwrap();
    let mut parts = Simulation::new(ComponentVehicle);
    configure(&mut parts, &maneuver).unwrap();
    for method in [
        modia_runtime::Method::Forward { width: 8 },
        modia_runtime::Method::Adjoint,
    ] {
        let a = flat
            .problem(0.0, 2.0, &opts)
            .unwrap()
            .gradient(&loss, &wrt, method)
            .unwrap();
        let b = parts
            .problem(0.0, 2.0, &opts)
            .unwrap()
            .gradient(&loss, &wrt, method)
            .unwrap();
        assert_eq!(a.value, b.value);
        for (k, (x, y)) in a.gradient.iter().zip(&b.gradient).enumerate() {
            assert!(
                (x - y).abs() <= 1e-9 * x.abs().max(1e-6),
                "{method:?}, direction {k}: flat {x}, components {y}"
            );
        }
    }
}
