//! ANN slots inside algebraic loops: the slot is evaluated whole inside the
//! loop's residual function, Newton solves the loop whichever
//! implementation fills the slot, and derivatives with respect to the
//! network weights come out of the Newton solve exactly.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Physics, Scaling};
use modia_runtime::{BlockKind, CheckpointMse, Method, Model, Options, Simulation, Wrt, model};

model! {
    /// A sine source driving a resistor, a diode and a capacitor in series:
    /// for a given capacitor voltage, vR, vD and i form a nonlinear loop.
    pub model DiodePlain {
        param A = 5, w = 6.283185307179586, R = 100, C = 0.001, Is = 1e-12, Vt = 0.025;
        var vS, vR, vD(start = 0.6), i, vC(init = 0);
        equations {
            vS = A * sin(w * time);
            vS = vR + vD + vC;
            vR = R * i;
            #[name(diode_law)]
            i = Is * (exp(vD / Vt) - 1);
            C * der(vC) = i;
        }
    }

    /// The circuit with the diode's law in question: its current is a slot
    /// inside the loop.
    pub model DiodeSlot {
        extends DiodePlain;
        #[replace_with_ann(diode, inputs = [vD])]
        tag diode_law;
    }

    /// `a = 0.5 sin(b) + x` and `b = 0.3 a`: a loop of two equations.
    pub model CoupledPlain {
        var x(init = 1), a, b;
        equations {
            der(x) = -a;
            #[name(law_a)]
            a = 0.5 * sin(b) + x;
            #[name(law_b)]
            b = 0.3 * a;
        }
    }

    /// Each equation a slot, reading the other's output: one of their
    /// outputs has to be a tearing variable, whose slot gives the loop's
    /// residual.
    pub model Coupled {
        extends CoupledPlain;
        #[replace_with_ann(f)]
        tag law_a;
        #[replace_with_ann(g)]
        tag law_b;
    }

    /// A slot whose given input `c` is computed from its output: with a
    /// network, `a = net(c, x)` and `c = a + 1` are an algebraic loop; the
    /// physics, `a = x / 2`, gives `x' = −x/2 − 1`.
    pub model Feedback {
        var x(init = 1.0), a, c;
        equations {
            der(x) = -c;
            #[replace_with_ann(s, inputs = [c, x])]
            a = 0.5 * x;
            c = a + 1;
        }
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

/// A small network for the diode, its output scaled to milliamperes.
fn diode_net() -> Mlp {
    Mlp::new(&[1, 5, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(7)
        .with_output_scaling(Scaling {
            offset: vec![0.0],
            scale: vec![1000.0],
        })
        .unwrap()
}

#[test]
fn the_report_places_the_slot_in_its_loop() {
    let s = DiodeSlot.structure();
    let slot = s.slot("diode").unwrap();
    assert_eq!(slot.outputs, ["i"]);
    assert_eq!(slot.inputs, ["vD"]);
    let b = slot.algebraic_loop.expect("the slot lies in a loop");
    let block = &s.blocks[b];
    assert_eq!(block.kind, BlockKind::Nonlinear);
    assert_eq!(block.equations.len(), 3);
    // The slot's own equation is never the residual.
    assert!(!block.residuals.contains(&slot.equations[0]), "{s}");
    assert!(
        s.to_string()
            .contains(&format!("in the algebraic loop of block {b}")),
        "{s}"
    );
}

#[test]
fn physics_in_a_loop_matches_the_untagged_circuit() {
    let opts = tight().saveat_every(0.05);
    let tagged = Simulation::with_slots(DiodeSlot, (Physics::new(1, 1),))
        .unwrap()
        .simulate(0.0, 1.0, &opts)
        .unwrap();
    let plain = Simulation::new(DiodePlain)
        .simulate(0.0, 1.0, &opts)
        .unwrap();
    assert_eq!(tagged.t().len(), plain.t().len());
    for name in ["vC", "vD", "i"] {
        for (k, (a, b)) in tagged[name].iter().zip(&plain[name]).enumerate() {
            assert!(
                (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
                "{name} at t = {}: {a} vs {b}",
                tagged.t()[k]
            );
        }
    }
    // The diode conducts: the capacitor charges to near the peak minus the
    // diode drop.
    let peak = tagged["vC"].iter().fold(0.0f64, |m, v| m.max(*v));
    assert!(peak > 3.5 && peak < 5.0, "{peak}");
}

#[test]
fn a_network_in_the_loop_satisfies_the_loop_equations() {
    let net = diode_net();
    let sim = Simulation::with_slots(DiodeSlot, (net.clone(),)).unwrap();
    let sol = sim.simulate(0.0, 0.5, &tight().saveat_every(0.05)).unwrap();
    let w = sim.weights();
    for k in 0..sol.t().len() {
        let (vs, vr, vd, i, vc) = (
            sol["vS"][k],
            sol["vR"][k],
            sol["vD"][k],
            sol["i"][k],
            sol["vC"][k],
        );
        let mut out = [0.0];
        modia_runtime::Slot::eval(&net, &[vd], w, &mut out);
        assert!((i - out[0]).abs() < 1e-12, "i = {i}, net(vD) = {}", out[0]);
        assert!((vs - (vr + vd + vc)).abs() < 1e-9, "mesh at {}", sol.t()[k]);
        assert!((vr - 100.0 * i).abs() < 1e-9);
    }
}

#[test]
fn weight_gradients_through_the_newton_solve_match_central_differences() {
    let sim = Simulation::with_slots(DiodeSlot, (diode_net(),)).unwrap();
    let p = sim.parameters();
    let weights = sim.slot_weights("diode").unwrap();
    let ts = vec![0.1, 0.2, 0.3, 0.4];
    let loss = CheckpointMse::new(&["vC"], ts, vec![vec![0.5]; 4]).unwrap();
    let opts = tight().dense(false);
    // Every weight and the resistance, which reaches the loop as a known input.
    let r = sim.parameter_names().iter().position(|n| n == "R").unwrap();
    let wrt = Wrt::param_range(weights.clone()).and(Wrt::param_range(r..r + 1));
    let run = |p: &[f64], wrt: &Wrt| {
        let mut at = sim.clone();
        at.set("R", p[r])
            .unwrap()
            .set_weights(&p[weights.clone()])
            .unwrap();
        at.problem(0.0, 0.4, &opts)
            .unwrap()
            .gradient(&loss, wrt, Method::Auto)
            .unwrap()
    };
    let g = run(&p, &wrt);
    let indices: Vec<usize> = weights.clone().chain([r]).collect();
    assert_eq!(g.gradient.len(), indices.len());
    let scale = g.gradient.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(scale > 0.0);
    for (k, &i) in indices.iter().enumerate() {
        let h = 1e-5 * p[i].abs().max(0.1);
        let (mut plus, mut minus) = (p.clone(), p.clone());
        plus[i] += h;
        minus[i] -= h;
        let fd =
            (run(&plus, &Wrt::default()).value - run(&minus, &Wrt::default()).value) / (2.0 * h);
        assert!(
            (g.gradient[k] - fd).abs() <= 1e-5 * fd.abs().max(1e-3 * scale),
            "{}: forward {} vs central {fd}",
            sim.parameter_names()[i],
            g.gradient[k]
        );
    }
}

#[test]
fn two_slots_feeding_each_other_tear_at_one_output() {
    let s = Coupled.structure();
    let (f, g) = (s.slot("f").unwrap(), s.slot("g").unwrap());
    assert_eq!(f.algebraic_loop, g.algebraic_loop);
    let block = &s.blocks[f.algebraic_loop.unwrap()];
    assert_eq!(block.tearing_variables.len(), 1, "{s}");
    assert!(["a", "b"].contains(&block.tearing_variables[0]), "{s}");
    let opts = tight().saveat_every(0.1);
    let tagged = Simulation::new(Coupled).simulate(0.0, 2.0, &opts).unwrap();
    let plain = Simulation::new(CoupledPlain)
        .simulate(0.0, 2.0, &opts)
        .unwrap();
    for (a, b) in tagged["x"].iter().zip(&plain["x"]) {
        assert!((a - b).abs() < 1e-10, "{a} vs {b}");
    }
    for k in 0..tagged.t().len() {
        let (x, a, b) = (tagged["x"][k], tagged["a"][k], tagged["b"][k]);
        assert!((a - (0.5 * b.sin() + x)).abs() < 1e-12 && (b - 0.3 * a).abs() < 1e-12);
    }
}

#[test]
fn a_given_input_fed_by_the_output_closes_a_loop_that_newton_solves() {
    let s = Feedback.structure();
    assert!(s.slot("s").unwrap().algebraic_loop.is_some(), "{s}");
    // The physics: x = 3 exp(−t/2) − 2.
    let sol = Simulation::new(Feedback)
        .simulate(0.0, 2.0, &tight().saveat_every(0.25))
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        let exact = 3.0 * (-t / 2.0).exp() - 2.0;
        assert!((sol["x"][k] - exact).abs() < 1e-9, "t = {t}");
    }
    // A network: c = net(c, x) + 1 at every saved point.
    let net = Mlp::new(&[2, 4, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(11);
    let sim = Simulation::with_slots(Feedback, (net.clone(),)).unwrap();
    let sol = sim.simulate(0.0, 1.0, &tight().saveat_every(0.25)).unwrap();
    for k in 0..sol.t().len() {
        let (x, a, c) = (sol["x"][k], sol["a"][k], sol["c"][k]);
        let mut out = [0.0];
        modia_runtime::Slot::eval(&net, &[c, x], sim.weights(), &mut out);
        assert!((a - out[0]).abs() < 1e-12 && (c - (a + 1.0)).abs() < 1e-9);
    }
}

#[test]
fn the_adjoint_runs_through_loops_with_the_physics_and_with_a_network_there() {
    use modia_runtime::ErrorNorm;
    let opts = Options::default()
        .rtol(1e-6)
        .error_norm(ErrorNorm::ValuesOnly);
    fn agree<S: modia_runtime::Slots + Sync>(
        sim: &Simulation<DiodeSlot, S>,
        wrt: &Wrt,
        opts: &Options,
    ) {
        let loss = CheckpointMse::new(&["vC"], vec![0.1, 0.3], vec![vec![0.5]; 2]).unwrap();
        let prob = sim.problem(0.0, 0.3, opts).unwrap();
        let adjoint = prob.gradient(&loss, wrt, Method::Adjoint).unwrap();
        let forward = prob
            .gradient(&loss, wrt, Method::Forward { width: 8 })
            .unwrap();
        assert!(adjoint.gradient.iter().any(|a| *a != 0.0));
        for (a, f) in adjoint.gradient.iter().zip(&forward.gradient) {
            assert!(
                (a - f).abs() <= 1e-9 * f.abs().max(1e-12),
                "adjoint {a} vs forward {f}"
            );
        }
    }
    agree(
        &Simulation::new(DiodeSlot),
        &Wrt::params(&["R", "C", "Is"]),
        &opts,
    );
    // A network with weights inside the loop: the generated reverse sweep
    // takes it by the implicit function theorem.
    let sim = Simulation::with_slots(DiodeSlot, (diode_net(),)).unwrap();
    agree(
        &sim,
        &Wrt::param_range(sim.slot_weights("diode").unwrap()),
        &opts,
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    let net = |inputs| {
        Mlp::new(&[inputs, 4, 1], &[Activation::Tanh, Activation::Identity])
            .unwrap()
            .with_seed(inputs as u64)
    };
    vjp_check::check(&DiodePlain, &(), 1);
    vjp_check::check(&DiodeSlot, &(), 2);
    vjp_check::check(&DiodeSlot, &(diode_net(),), 3);
    vjp_check::check(&CoupledPlain, &(), 4);
    vjp_check::check(&Coupled, &(), 5);
    let inputs = |slot| Coupled.structure().slot(slot).unwrap().inputs.len();
    vjp_check::check(&Coupled, &(net(inputs("f")), net(inputs("g"))), 6);
    vjp_check::check(&Feedback, &(), 7);
    vjp_check::check(&Feedback, &(net(2),), 8);
}
