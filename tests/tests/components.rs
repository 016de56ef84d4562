//! Components, connectors, inheritance and reuse across crates: Modia's
//! test circuits and mechanical and thermal systems from the standard
//! library (another crate), against their analytic solutions.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};
use modia_runtime::library::{heat, rotational, translational};
use modia_runtime::{Model, Options, Simulation, model};

model! {
    /// Modia's FilterCircuit: 10 V, 5 Ω, 2 F charged from 3 V.
    pub model FilterCircuit {
        R: Resistor(R = 5.0);
        C: Capacitor(C = 2.0, v(init = 3.0));
        V: ConstantVoltage(V = 10.0);
        ground: Ground;
        connect(V.p, R.p);
        connect(R.n, C.p);
        connect(C.n, V.n, ground.p);
    }

    /// Modia's FilterCircuit2: an inner resistance in series, and a
    /// parameter of the circuit bound into a component.
    pub model FilterCircuit2 {
        param r = 50.0;
        Ri: Resistor(R = 10.0);
        R: Resistor(R = 2.0 * r);
        C: Capacitor(C = 2.5e-3);
        V: ConstantVoltage(V = 10.0);
        ground: Ground;
        connect(V.p, Ri.p);
        connect(Ri.n, R.p);
        connect(R.n, C.p);
        connect(C.n, V.n, ground.p);
    }

    /// A heat-transfer rod: a fixed temperature heats a capacity through a conductor.
    pub model HeatRod {
        source: heat::FixedTemperature(T = 393.15);
        conductor: heat::ThermalConductor(G = 100.0);
        capacity: heat::HeatCapacitor(C = 200.0, T(init = 293.15));
        connect(source.port, conductor.port_a);
        connect(conductor.port_b, capacity.port);
    }

    /// A damped spring–mass.
    pub model SpringMass {
        mass: translational::Mass(m = 2.0, s(init = 0.3), v(init = 0.0));
        spring: translational::Spring(c = 50.0);
        damper: translational::Damper(d = 4.0);
        wall: translational::Fixed;
        connect(wall.flange, spring.flange_a, damper.flange_a);
        connect(spring.flange_b, damper.flange_b, mass.flange_a);
    }

    /// A rotational inertia–spring–damper.
    pub model Torsion {
        inertia: rotational::Inertia(J = 0.5, phi(init = 0.0), w(init = 2.0));
        spring: rotational::Spring(c = 8.0);
        damper: rotational::Damper(d = 1.0);
        fixed: rotational::Fixed;
        connect(fixed.flange, spring.flange_a, damper.flange_a);
        connect(spring.flange_b, damper.flange_b, inertia.flange_a);
    }

    /// A mass of the library as a base, with Newton's law replaced by one
    /// with a constant extra force `F` (its flanges stay).
    pub model PushedMass {
        extends translational::Mass(m = 4.0);
        param F = 2.0;
        equations {
            #[replaces(newton)]
            m * a = flange_a.f + flange_b.f + F;
        }
    }

    /// The pushed mass as a component on a spring.
    pub model PushedOscillator {
        mass: PushedMass(s(init = 0.0), v(init = 0.0));
        spring: translational::Spring(c = 16.0);
        wall: translational::Fixed;
        connect(wall.flange, spring.flange_a);
        connect(spring.flange_b, mass.flange_a);
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

#[test]
fn filter_circuit_matches_the_exponential() {
    let sol = Simulation::new(FilterCircuit)
        .simulate(0.0, 10.0, &tight())
        .unwrap();
    assert_eq!(FilterCircuit::STATES, ["C.v"]);
    let e1 = (-1f64).exp();
    let at = |name: &str| sol.at(name, 10.0).unwrap();
    assert!(
        (at("C.v") - (10.0 - 7.0 * e1)).abs() < 1e-8,
        "{}",
        at("C.v")
    );
    assert!((at("C.v") - 7.4248439).abs() < 1e-7);
    assert!((at("R.v") - 7.0 * e1).abs() < 1e-8);
    assert!((at("R.v") - 2.575156).abs() < 1e-6);
    assert_eq!(at("C.n.v"), 0.0);
    assert_eq!(at("ground.p.i"), 0.0);
    // Currents by hierarchical name, with Modelica's signs.
    let i = at("R.i");
    assert!((i - 7.0 * e1 / 5.0).abs() < 1e-8);
    assert_eq!(at("R.p.i"), i);
    assert_eq!(at("C.p.i"), i);
    assert_eq!(at("C.n.i"), -i);
    assert_eq!(at("V.p.i"), -i);
    assert_eq!(at("R.n.v"), at("C.v"));
    // Every variable of every component is a signal.
    for name in [
        "V.v",
        "V.i",
        "R.p.v",
        "R.n.i",
        "C.i",
        "ground.p.v",
        "der(C.v)",
    ] {
        assert!(sol.names().contains(&name), "{name} in {:?}", sol.names());
    }
}

#[test]
fn filter_circuit_structure_has_its_connections_eliminated_as_aliases() {
    let s = FilterCircuit.structure();
    println!("{s}");
    // 20 unknowns and 20 equations flattened; 3 remain after alias
    // elimination (the report shows them as written), 17 are aliases.
    assert_eq!(s.aliases.len(), 17, "{s}");
    assert_eq!(s.equations.len(), 3);
    for (name, value) in [
        ("R.p.v", "V.V"),
        ("C.p.v", "C.v"),
        ("C.n.v", "0"),
        ("ground.p.v", "0"),
        ("ground.p.i", "0"),
        ("C.i", "R.i"),
    ] {
        let alias = s.alias(name).unwrap_or_else(|| panic!("{name} in {s}"));
        assert_eq!(alias.value, value, "{s}");
        // The report prints each eliminated variable with its value.
        assert!(
            s.to_string().contains(&format!("\n  {name} = {value}\n")),
            "{s}"
        );
    }
    assert!(
        s.to_string()
            .contains("aliases eliminated before matching (17):"),
        "{s}"
    );
    // Every flattened variable is either left to solve or an alias.
    let solved: Vec<&str> = s.equations.iter().map(|e| e.solved_for).collect();
    assert!(s.aliases.iter().all(|a| !solved.contains(&a.name)));
    assert_eq!(solved.len() + s.aliases.len(), 20);
    // No connection equation is left to solve.
    assert!(
        s.equations.iter().all(|e| !e.text.contains(".p.v = ")),
        "{s}"
    );
    let derivatives = &FilterCircuit::SOURCE[FilterCircuit::SOURCE.find("fn derivatives").unwrap()
        ..FilterCircuit::SOURCE.find("fn derivatives_vjp").unwrap()];
    let assignments = derivatives
        .lines()
        .filter(|l| {
            l.trim_start().starts_with("let ")
                && !l.contains("params[")
                && !l.contains("states[")
                && !l.contains("::modia_runtime::__private::")
        })
        .count();
    println!("{derivatives}");
    // R.v = V.V - C.v; R.i = R.v / R.R; der(C.v) = R.i / C.C.
    assert_eq!(assignments, 3, "{derivatives}");
}

#[test]
fn filter_circuit2_follows_its_bound_parameter() {
    let mut sim = Simulation::new(FilterCircuit2);
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    let exact = 10.0 * (1.0 - (-1.0f64 / 0.275).exp());
    assert!(
        (sol.final_state()[0] - exact).abs() < 1e-8,
        "{}",
        sol.final_state()[0]
    );
    assert!((exact - 9.7365202).abs() < 1e-7);
    // `R.R = 2 r` follows r, and can itself be set by its hierarchical name.
    let p = |sim: &Simulation<FilterCircuit2>, name: &str| {
        sim.parameters()[FilterCircuit2::PARAMETERS
            .iter()
            .position(|n| *n == name)
            .unwrap()]
    };
    assert_eq!(p(&sim, "R.R"), 100.0);
    sim.set("r", 20.0).unwrap();
    assert_eq!(p(&sim, "R.R"), 40.0);
    sim.set("R.R", 140.0).unwrap();
    let sol = sim.simulate(0.0, 1.0, &tight()).unwrap();
    let exact = 10.0 * (1.0 - (-1.0f64 / 0.375).exp());
    assert!((sol.final_state()[0] - exact).abs() < 1e-8);
}

#[test]
fn heat_rod_approaches_the_source_temperature() {
    let sol = Simulation::new(HeatRod)
        .simulate(0.0, 15.0, &tight())
        .unwrap();
    let t = sol.at("capacity.T", 15.0).unwrap();
    assert!((t - (393.15 - 100.0 * (-7.5f64).exp())).abs() < 1e-8, "{t}");
    assert!((t - 393.0946916).abs() < 1e-6);
    let q = sol.at("conductor.Q_flow", 15.0).unwrap();
    assert!((q - 100.0 * (393.15 - t)).abs() < 1e-6);
}

/// `x'' + 2δ x' + ω0² x = 0` from `x(0) = x0`, `x'(0) = v0`, underdamped.
fn damped(x0: f64, v0: f64, delta: f64, w0: f64, t: f64) -> f64 {
    let wd = (w0 * w0 - delta * delta).sqrt();
    (-delta * t).exp() * (x0 * (wd * t).cos() + (v0 + delta * x0) / wd * (wd * t).sin())
}

#[test]
fn spring_mass_matches_its_closed_form() {
    let sol = Simulation::new(SpringMass)
        .simulate(0.0, 3.0, &tight().saveat_every(0.5))
        .unwrap();
    assert_eq!(SpringMass::STATES, ["mass.s", "mass.v"]);
    for (k, &t) in sol.t().iter().enumerate() {
        let exact = damped(0.3, 0.0, 4.0 / (2.0 * 2.0), 5.0, t);
        assert!((sol["mass.s"][k] - exact).abs() < 1e-8, "t = {t}");
        assert!((sol["spring.f"][k] - 50.0 * sol["mass.s"][k]).abs() < 1e-9);
    }
}

#[test]
fn inertia_spring_damper_matches_its_closed_form() {
    let sol = Simulation::new(Torsion)
        .simulate(0.0, 3.0, &tight().saveat_every(0.5))
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        let exact = damped(0.0, 2.0, 1.0 / (2.0 * 0.5), 4.0, t);
        assert!((sol["inertia.phi"][k] - exact).abs() < 1e-8, "t = {t}");
        assert!((sol["damper.tau"][k] - sol["damper.w_rel"][k]).abs() < 1e-12);
    }
}

#[test]
fn a_replaced_equation_of_a_base_from_another_crate_changes_the_result_as_predicted() {
    // m x'' = -c x + F from rest: x = F/c (1 - cos(ω t)), ω = sqrt(c/m) = 2.
    let sol = Simulation::new(PushedOscillator)
        .simulate(0.0, 2.0, &tight().saveat_every(0.25))
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        let exact = 2.0 / 16.0 * (1.0 - (2.0 * t).cos());
        assert!((sol["mass.s"][k] - exact).abs() < 1e-8, "t = {t}");
    }
    // The base's other equations are inherited unchanged.
    assert_eq!(sol["mass.flange_b.f"], vec![0.0; sol.len()][..]);
    let s = PushedOscillator.structure();
    assert!(
        s.equations
            .iter()
            .any(|e| e.text == "mass.m * mass.a = mass.flange_a.f + mass.flange_b.f + mass.F"),
        "{s}"
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&FilterCircuit, &(), 1);
    vjp_check::check(&FilterCircuit2, &(), 2);
    vjp_check::check(&HeatRod, &(), 3);
    vjp_check::check(&SpringMass, &(), 4);
    vjp_check::check(&Torsion, &(), 5);
    vjp_check::check(&PushedOscillator, &(), 7);
}
