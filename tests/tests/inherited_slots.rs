//! `#[replace_with_ann(..)] tag a, b;`: a grey-box variant derived from an
//! untagged base by tagging named inherited equations, without restating
//! them. The derived model's slot report is that of the tagged equations,
//! its physics is the base's bit for bit, and a network fills the slot.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::{Model, Options, Simulation, Slot, model};

model! {
    /// A car braking on a slope of its own making: the axle loads shift
    /// with the speed, and friction on both axles decelerates it. No tags.
    pub model Braking {
        param m = 1200.0, g = 9.81, h = 0.5, l = 2.5, mu = 0.8, c = 0.3;
        var x(init = 0.0), v(init = 20.0), f_F, f_R, f;
        equations {
            der(x) = v;
            #[name(load_f)]
            f_F = m * g * (0.55 + h * c * v / (l * g));
            #[name(load_r)]
            f_R = m * g * (0.45 - h * c * v / (l * g));
            #[name(friction)]
            f = mu * (f_F + f_R) * v / (1 + v * v);
            m * der(v) = -f;
        }
    }

    /// The grey-box variant: both axle loads form the slot `loads`, with
    /// the inputs in the given order.
    pub model BrakingGreyBox {
        extends Braking;
        #[replace_with_ann(loads, inputs = [v, m, g, h, l])]
        tag load_f, load_r;
    }

    /// The same tags without an `inputs` list, one level further down: the
    /// tags are inherited, and the inputs are derived.
    pub model BrakingDerivedInputs {
        extends Braking(mu = 0.8);
        #[replace_with_ann(loads)] tag load_f;
        #[replace_with_ann(loads)] tag load_r;
    }

    /// A tagged model's tags are inherited by what extends it.
    pub model BrakingGreyBoxAgain {
        extends BrakingGreyBox;
    }

    /// A flange: angle and torque.
    pub connector Flange { potential phi; flow tau; }

    /// A rotating drum whose drag law is a slot, written with the
    /// component's own names.
    pub model Drum {
        param J = 2.0, c = 0.5;
        flange: Flange;
        var w(init = 1.0), drag;
        equations {
            der(flange.phi) = w;
            #[replace_with_ann(drag_law, inputs = [w, c])]
            drag = c * w * abs(w);
            J * der(w) = flange.tau - drag;
        }
    }

    /// The same drum with a linear drag and no slot.
    pub model LinearDrum {
        param J = 2.0, c = 0.5;
        flange: Flange;
        var w(init = 1.0), drag;
        equations {
            der(flange.phi) = w;
            drag = c * w;
            J * der(w) = flange.tau - drag;
        }
    }

    /// Two drums on a shaft: each instance's tag is a slot of its own,
    /// named and fed with that instance's names.
    pub model TwoDrums {
        a: Drum(c = 0.25);
        b: Drum;
        connect(a.flange, b.flange);
    }

    /// The second drum replaced by one without a slot.
    pub model OneDrum {
        extends TwoDrums(replace b: LinearDrum);
    }
}

#[test]
fn a_tag_written_in_a_component_is_a_slot_of_each_instance() {
    let s = TwoDrums.structure();
    let names: Vec<&str> = s.slots.iter().map(|x| x.name).collect();
    assert_eq!(names, ["a.drag_law", "b.drag_law"]);
    assert_eq!(s.slot("a.drag_law").unwrap().inputs, ["a.w", "a.c"]);
    assert_eq!(s.slot("b.drag_law").unwrap().inputs, ["b.w", "b.c"]);
    assert_eq!(s.slot("b.drag_law").unwrap().outputs, ["b.drag"]);
    // One shaft of inertia 4, dragged by 0.25 w |w| (the slot's physics)
    // and 0.5 w (the replacing drum): 4 w' = -(0.5 w + 0.25 w^2), w(0) = 1,
    // whose solution is w = b e^(-bt/J) / (b + a (1 - e^(-bt/J))).
    let sol = Simulation::new(OneDrum)
        .simulate(
            0.0,
            2.0,
            &Options::default().rtol(1e-10).atol(1e-12).saveat_every(0.5),
        )
        .unwrap();
    // One slot left after the replacement, and the linear drag in the other.
    assert_eq!(OneDrum.structure().slots.len(), 1);
    for (k, &t) in sol.t().iter().enumerate() {
        let w = sol["a.w"][k];
        assert!((sol["b.drag"][k] - 0.5 * w).abs() <= 1e-12, "t = {t}");
        assert!(
            (sol["a.drag"][k] - 0.25 * w * w.abs()).abs() <= 1e-12,
            "t = {t}"
        );
        let e = (-0.5 * t / 4.0f64).exp();
        let exact = 0.5 * e / (0.5 + 0.25 * (1.0 - e));
        assert!((w - exact).abs() <= 1e-8, "t = {t}: {w} against {exact}");
    }
}

#[test]
fn the_slot_report_is_that_of_the_tagged_inherited_equations() {
    let s = BrakingGreyBox.structure();
    let slot = s.slot("loads").unwrap();
    println!("{s}");
    assert_eq!(slot.outputs, ["f_F", "f_R"]);
    assert_eq!(slot.inputs, ["v", "m", "g", "h", "l"]);
    assert!(slot.inputs_given);
    assert_eq!(slot.influences, ["v"]);
    assert_eq!(slot.algebraic_loop, None);
    let texts: Vec<&str> = slot
        .equations
        .iter()
        .map(|&e| s.equations[e].text)
        .collect();
    assert_eq!(
        texts,
        [
            "f_F = m * g * (0.55 + h * c * v / (l * g))",
            "f_R = m * g * (0.45 - h * c * v / (l * g))"
        ]
    );
    // Derived inputs: the documented order of first appearance.
    let derived = BrakingDerivedInputs.structure().slot("loads").unwrap();
    assert_eq!(derived.outputs, ["f_F", "f_R"]);
    assert_eq!(derived.inputs, ["m", "g", "h", "c", "v", "l"]);
    assert!(!derived.inputs_given);
    // One level further down, the same slot.
    assert_eq!(BrakingGreyBoxAgain.structure().slots, s.slots);
    // The base has none.
    assert!(Braking.structure().slots.is_empty());
}

#[test]
fn physics_in_the_slot_is_the_untagged_base_bit_for_bit() {
    assert_eq!(BrakingGreyBox::PARAMETERS, Braking::PARAMETERS);
    let (mut p, mut q) = ([0.0; 6], [0.0; 6]);
    Braking.resolve_parameters(&[None; 6], &mut p);
    BrakingGreyBox.resolve_parameters(&[None; 6], &mut q);
    assert_eq!(p, q);
    for state in [[0.0, 20.0], [13.7, 4.25], [-2.0, -0.3]] {
        let (mut a, mut b, mut c) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        Braking.derivatives(0.0, &state, &p, &(), &mut a).unwrap();
        BrakingGreyBox
            .derivatives(0.0, &state, &q, &(), &mut b)
            .unwrap();
        BrakingDerivedInputs
            .derivatives(0.0, &state, &q, &(), &mut c)
            .unwrap();
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
        assert_eq!(a.map(f64::to_bits), c.map(f64::to_bits));
    }
    let opts = Options::default().rtol(1e-8).saveat_every(0.5);
    let base = Simulation::new(Braking).simulate(0.0, 5.0, &opts).unwrap();
    let grey = Simulation::new(BrakingGreyBox)
        .simulate(0.0, 5.0, &opts)
        .unwrap();
    for name in ["x", "v", "f_F", "f_R", "f"] {
        assert_eq!(base[name], grey[name], "{name}");
    }
}

#[test]
fn a_network_in_the_slot_runs() {
    let net = Mlp::new(&[5, 8, 2], &[Activation::Tanh, Activation::Softplus])
        .unwrap()
        .with_seed(3);
    let theta = net.initial_weights();
    let mut sim = Simulation::with_slots(BrakingGreyBox, (net.clone(),)).unwrap();
    assert_eq!(sim.parameter_names().len(), 6 + theta.len());
    sim.set_weights(&theta).unwrap();
    let sol = sim
        .simulate(0.0, 2.0, &Options::default().saveat_every(0.5))
        .unwrap();
    // The network's loads drive the friction that the rest of the base computes.
    let (mut p, mut loads) = ([0.0; 6], [0.0; 2]);
    BrakingGreyBox.resolve_parameters(&[None; 6], &mut p);
    for (k, &t) in sol.t().iter().enumerate() {
        let v = sol["v"][k];
        net.eval(&[v, p[0], p[1], p[2], p[3]], &theta, &mut loads);
        assert!(v.is_finite(), "t = {t}");
        assert_eq!(sol["f_F"][k], loads[0], "t = {t}");
        assert_eq!(sol["f_R"][k], loads[1], "t = {t}");
        let f = p[4] * (loads[0] + loads[1]) * v / (1.0 + v * v);
        assert!(
            (sol["f"][k] - f).abs() <= 1e-12 * f.abs().max(1.0),
            "t = {t}"
        );
    }
    // Without the network, the physics: the base model's trajectory.
    assert_ne!(
        sol["v"],
        Simulation::new(Braking)
            .simulate(0.0, 2.0, &Options::default().saveat_every(0.5))
            .unwrap()["v"]
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    let net = Mlp::new(&[5, 8, 2], &[Activation::Tanh, Activation::Softplus])
        .unwrap()
        .with_seed(3);
    vjp_check::check(&Braking, &(), 1);
    vjp_check::check(&BrakingGreyBox, &(), 2);
    vjp_check::check(&BrakingGreyBox, &(net.clone(),), 3);
    // Its derived inputs are six (m, g, h, c, v, l).
    let six = Mlp::new(&[6, 8, 2], &[Activation::Tanh, Activation::Softplus])
        .unwrap()
        .with_seed(4);
    vjp_check::check(&BrakingDerivedInputs, &(six,), 4);
    vjp_check::check(&BrakingGreyBoxAgain, &(net,), 5);
}
