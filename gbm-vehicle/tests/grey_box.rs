//! The grey-box vehicle: the slot report of the tagged normal loads, the
//! physics in the slot as the reference, the paper's network in it, weight
//! gradients, and saving and loading the parameter vector.

mod common;

use gbm_vehicle::experiment::{SPAN, options, run};
use gbm_vehicle::grey_box::{PaperNetwork, fitted_theta, paper_network, simulation};
use gbm_vehicle::{HandWrittenVehicle, Maneuver, VehicleReference};
use modia_runtime::ann::Mlp;
use modia_runtime::{CheckpointMse, Method, Model, SetupError, SimError, Simulation, Slot, Wrt};

#[test]
fn the_slot_report_lists_the_papers_inputs_and_outputs() {
    let s = VehicleReference.structure();
    assert_eq!(s.slots.len(), 1);
    let fxz = s.slot("fxz").unwrap();
    assert_eq!(fxz.outputs, ["f_Rz", "f_Fz"]);
    assert_eq!(
        fxz.inputs,
        [
            "h", "mu_Fx", "delta", "mu_Fy", "l_F", "m", "g", "mu_Rx", "l_R"
        ]
    );
    assert!(fxz.inputs_given);
    assert_eq!(fxz.internals, ["A"]);
    assert_eq!(fxz.algebraic_loop, None);
    // The loads reach every dynamic equation but the kinematic ones.
    assert_eq!(
        fxz.influences,
        ["xdot", "ydot", "psidot", "omega_F", "omega_R"]
    );
    let texts: Vec<&str> = fxz.equations.iter().map(|&e| s.equations[e].text).collect();
    assert_eq!(texts[2], "f_Fz = m * g - f_Rz");
    let table = fxz.to_string();
    assert!(table.contains("outputs (2): f_Rz, f_Fz"), "{table}");
    assert!(
        table.contains("inputs  (9, given): h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R"),
        "{table}"
    );
}

#[test]
fn the_papers_network_fits_the_slot() {
    let net = paper_network(1);
    assert_eq!(
        (net.n_inputs(), net.n_outputs(), net.n_weights()),
        (9, 2, 232)
    );
    let sim = simulation(VehicleReference, &Maneuver::P1, &fitted_theta()).unwrap();
    assert_eq!(
        sim.parameters().len(),
        VehicleReference::PARAMETERS.len() + 232
    );
    let names = sim.parameter_names();
    assert_eq!(
        names[VehicleReference::PARAMETERS.len()],
        "fxz.layer1.weight[1,1]"
    );
    assert_eq!(names.last().unwrap(), "fxz.layer3.bias[2]");
    let range = sim.slot_weights("fxz").unwrap();
    assert_eq!(
        range,
        VehicleReference::PARAMETERS.len()..VehicleReference::PARAMETERS.len() + 232
    );
    // A network of the wrong shape is refused with what differs.
    let wrong = Mlp::new(
        &[8, 10, 2],
        &[
            modia_runtime::ann::Activation::Relu,
            modia_runtime::ann::Activation::Identity,
        ],
    )
    .unwrap();
    let err = Simulation::with_slots(VehicleReference, (wrong,))
        .err()
        .unwrap();
    assert!(
        err.to_string().contains("slot `fxz` takes 9 inputs"),
        "{err}"
    );
}

#[test]
fn the_network_in_the_slot_computes_the_loads_and_drives_the_car() {
    // At the fitted weights the loads are the network's, and the car stays
    // close to the reference trajectory of p1.
    let theta = fitted_theta();
    let sim = simulation(VehicleReference, &Maneuver::P1, &theta).unwrap();
    let sol = sim
        .simulate(SPAN.0, 10.0, &options(&Maneuver::P1, 1e-8, 1e-10, 0.05))
        .unwrap();
    let reference = run(&Maneuver::P1, 1e-8, 1e-10, 0.05).unwrap();
    let dx = (sol.at("x", 10.0).unwrap() - reference.at("x", 10.0).unwrap()).abs();
    let dy = (sol.at("y", 10.0).unwrap() - reference.at("y", 10.0).unwrap()).abs();
    assert!(
        dx < 5.0 && dy < 5.0,
        "grey box off the reference by {dx} m, {dy} m"
    );
    assert!(dx > 0.0, "the network, not the physics, computed the loads");
    // The observed loads are the network's output at the observed inputs.
    let k = 40;
    let p = sim.parameters();
    let param = |n: &str| {
        p[VehicleReference::PARAMETERS
            .iter()
            .position(|x| *x == n)
            .unwrap()]
    };
    let v = [
        param("h"),
        sol["mu_Fx"][k],
        sol["delta"][k],
        sol["mu_Fy"][k],
        param("l_F"),
        param("m"),
        param("g"),
        sol["mu_Rx"][k],
        param("l_R"),
    ];
    let mut loads = [0.0; 2];
    paper_network(0).eval(&v, &theta, &mut loads);
    assert_eq!([sol["f_Rz"][k], sol["f_Fz"][k]], loads);
    assert!(
        sol["A"][k].is_nan(),
        "the replaced physics' internal variable is not computed"
    );
}

#[test]
fn with_the_physics_in_the_slot_the_model_is_the_reference() {
    // Same derivatives as the hand-written reference at a generic state.
    let mut p = vec![0.0; VehicleReference::PARAMETERS.len()];
    VehicleReference.resolve_parameters(&vec![None; p.len()], &mut p);
    let u = [28.0, 3.0, 0.2, 0.3, 50.0, 2.0, 95.0, 92.0];
    let mut dx = [0.0; 8];
    VehicleReference
        .derivatives(1.3, &u, &p, &(), &mut dx)
        .unwrap();
    let hand = HandWrittenVehicle::default();
    let mut dh = [0.0; 8];
    hand.derivatives(1.3, &u, &hand.parameter_vector(), &(), &mut dh)
        .unwrap();
    for i in 0..8 {
        assert!(
            (dx[i] - dh[i]).abs() <= 1e-12 * dh[i].abs().max(1.0),
            "{i}: {} vs {}",
            dx[i],
            dh[i]
        );
    }
    // A weight vector passed with `()` slots is a dimension error, not ignored.
    p.push(0.0);
    assert!(
        VehicleReference
            .derivatives(1.3, &u, &p, &(), &mut dx)
            .is_err()
    );
}

#[test]
fn weight_gradients_match_central_differences() {
    // d/dθ of a checkpoint MSE over a 2 s horizon, at sampled weights.
    let theta = fitted_theta();
    let sim = simulation(VehicleReference, &Maneuver::P1, &theta).unwrap();
    let opts = options(&Maneuver::P1, 1e-11, 1e-12, 0.05).dense(false);
    let ts: Vec<f64> = (1..=8).map(|k| 0.25 * k as f64).collect();
    let names = [VehicleReference::STATES[4], VehicleReference::STATES[5]];
    let targets: Vec<Vec<f64>> = ts.iter().map(|t| vec![30.0 * t - 0.5, 0.3]).collect();
    let loss = CheckpointMse::new(&names, ts, targets).unwrap();
    let p = sim.parameters();
    let range = sim.slot_weights("fxz").unwrap();
    let sampled: Vec<usize> = [0, 7, 33, 89, 90, 95, 104, 150, 199, 210, 221, 230, 231]
        .iter()
        .map(|k| range.start + k)
        .collect();
    let wrt = sampled
        .iter()
        .fold(Wrt::default(), |w, &i| w.and(Wrt::param_range(i..i + 1)));
    let gradient = |sim: &Simulation<VehicleReference, (PaperNetwork,)>, wrt: &Wrt| {
        sim.problem(SPAN.0, 2.0, &opts)
            .unwrap()
            .gradient(&loss, wrt, Method::Forward { width: 16 })
            .unwrap()
    };
    let g = gradient(&sim, &wrt);
    let value = |p: &[f64]| {
        let mut at = sim.clone();
        at.set_weights(&p[range.clone()]).unwrap();
        gradient(&at, &Wrt::default()).value
    };
    for (k, &i) in sampled.iter().enumerate() {
        // Large enough that the solver's own error (rtol 1e-11) does not dominate.
        let h = 1e-4 * p[i].abs().max(0.1);
        let (mut plus, mut minus) = (p.clone(), p.clone());
        plus[i] += h;
        minus[i] -= h;
        let fd = (value(&plus) - value(&minus)) / (2.0 * h);
        let scale = g.gradient.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(
            // 1e-5 relative; entries below 1e-3 of the largest one are
            // compared at 1e-5 of that size, where differences of the
            // solver's own error set the accuracy of the central quotient.
            (g.gradient[k] - fd).abs() <= 1e-5 * fd.abs().max(1e-3 * scale),
            "{}: forward {} vs central {fd}",
            sim.parameter_names()[i],
            g.gradient[k]
        );
    }
}

#[test]
fn parameters_round_trip_through_json_and_refuse_another_model() {
    let mut sim = simulation(VehicleReference, &Maneuver::P4, &fitted_theta()).unwrap();
    sim.set("m", 1500.0).unwrap();
    let json = sim.save_parameters_json();
    let mut other = simulation(
        VehicleReference,
        &Maneuver::P1,
        &paper_network(3).initial_weights(),
    )
    .unwrap();
    assert_ne!(other.parameters(), sim.parameters());
    other.load_parameters_json(&json).unwrap();
    assert_eq!(other.parameters(), sim.parameters());

    // Into the physics-only model (no weights): the count differs.
    let mut plain = Simulation::new(VehicleReference);
    let err = plain.load_parameters_json(&json).err().unwrap();
    assert!(matches!(
        err,
        SimError::Setup(SetupError::SavedLength {
            given: 253,
            parameters: 21,
            weights: 0,
            ..
        })
    ));
    assert!(
        err.to_string().contains(
            "the saved vector has 253 entries, but VehicleReference with these slots has 21"
        ),
        "{err}"
    );
    // Into another model: the name differs.
    let mut hand = Simulation::new(HandWrittenVehicle::default());
    let err = hand.load_parameters_json(&json).err().unwrap();
    assert!(
        err.to_string()
            .contains("saved from model `VehicleReference`"),
        "{err}"
    );
    // A renamed entry is named.
    let edited = json.replacen("fxz.layer2.bias[4]", "fxz.layer2.bias[40]", 1);
    let err = other.load_parameters_json(&edited).err().unwrap();
    assert!(
        err.to_string()
            .contains("is `fxz.layer2.bias[40]`, but the model's is `fxz.layer2.bias[4]`"),
        "{err}"
    );
}

/// DESIGN.md's step-size case: at the paper's tolerances (rtol 1e-3, atol
/// 1e-6) and the fitted weights, the gradient of the paper's loss with
/// respect to all 232 weights agrees with the tight-tolerance gradient to
/// 1e-2 (relative, in the 2-norm), with Tsit5 and with Rodas4, because the
/// error norm controls the partials too.
#[test]
fn paper_tolerance_weight_gradient_agrees_with_the_tight_one() {
    // rtol 1e-9 fails with a step-size underflow at t ≈ 1.0065 s, where a
    // ReLU unit switches and the partials' derivative jumps; 1e-8 is the
    // tightest reference that runs (seen: Tsit5 3.2e-3, Rodas4 1.9e-4).
    const TIGHT_RTOL: f64 = 1e-8;
    use gbm_vehicle::grey_box::{checkpoints, paper_loss};
    use modia_runtime::Solver;
    let maneuver = Maneuver::P1;
    let loss = paper_loss(&maneuver, checkpoints()).unwrap();
    let sim = simulation(VehicleReference, &maneuver, &fitted_theta()).unwrap();
    let wrt = Wrt::param_range(sim.slot_weights("fxz").unwrap());
    let grad = |opts: modia_runtime::Options| {
        sim.problem(0.0, 10.0, &opts)
            .unwrap()
            .gradient(&loss, &wrt, Method::Forward { width: 16 })
            .unwrap()
            .gradient
    };
    let tight = grad(options(&maneuver, TIGHT_RTOL, TIGHT_RTOL * 1e-2, 0.05));
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let loose = grad(options(&maneuver, 1e-3, 1e-6, 0.05).solver(solver));
        let rel = common::relative_distance(&loose, &tight);
        assert!(rel < 1e-2, "{solver:?}: relative gradient error {rel:e}");
    }
}
