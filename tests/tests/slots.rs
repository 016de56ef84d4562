//! ANN slots through the whole pipeline: the physics in a slot is the
//! untagged model bit for bit, networks and residual networks replace it,
//! and a user's own `Slot` plugs in.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Physics, Residual};
use modia_runtime::{Model, Options, Scalar, Simulation, Slot, Weights, model};

model! {
    /// A damped oscillator whose damping force is in question.
    pub model Damped {
        param k = 4.0, c = 0.3, m = 1.5;
        var x(init = 1.0), v(init = 0.0), f_d, f;
        equations {
            der(x) = v;
            m * der(v) = f - f_d;
            f = -k * x;
            #[replace_with_ann(drag)]
            f_d = c * v * (1 + 0.1 * v * v);
        }
    }

    /// The same model without the tag.
    pub model DampedPlain {
        param k = 4.0, c = 0.3, m = 1.5;
        var x(init = 1.0), v(init = 0.0), f_d, f;
        equations {
            der(x) = v;
            m * der(v) = f - f_d;
            f = -k * x;
            f_d = c * v * (1 + 0.1 * v * v);
        }
    }
}

/// A user's slot: linear damping `f_d = w0 * v` (inputs `[c, v]`).
#[derive(Clone)]
struct Linear;

impl Slot for Linear {
    fn n_inputs(&self) -> usize {
        2
    }
    fn n_outputs(&self) -> usize {
        1
    }
    fn n_weights(&self) -> usize {
        1
    }
    fn needs_physics(&self) -> bool {
        false
    }
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        outputs[0] = weights.at(0) * inputs[1];
    }
}

#[test]
fn the_report_derives_inputs_in_order_of_appearance() {
    let slot = Damped.structure().slot("drag").unwrap();
    assert_eq!(slot.outputs, ["f_d"]);
    assert_eq!(slot.inputs, ["c", "v"]);
    assert!(!slot.inputs_given);
    assert_eq!(slot.influences, ["v"]);
}

#[test]
fn physics_in_the_slot_is_the_untagged_model_bit_for_bit() {
    let (mut p, mut q) = ([0.0; 3], [0.0; 3]);
    Damped.resolve_parameters(&[None; 3], &mut p);
    DampedPlain.resolve_parameters(&[None; 3], &mut q);
    for state in [[1.0, 0.0], [0.3, -2.5], [-1.7, 0.9]] {
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        Damped.derivatives(0.4, &state, &p, &(), &mut a).unwrap();
        DampedPlain
            .derivatives(0.4, &state, &q, &(), &mut b)
            .unwrap();
        assert_eq!(a, b);
        let physics = (Physics::new(2, 1),);
        Damped
            .derivatives(0.4, &state, &p, &physics, &mut a)
            .unwrap();
        assert_eq!(a, b);
    }
    let opts = Options::default().rtol(1e-9).saveat_every(0.5);
    let tagged = Simulation::new(Damped).simulate(0.0, 10.0, &opts).unwrap();
    let plain = Simulation::new(DampedPlain)
        .simulate(0.0, 10.0, &opts)
        .unwrap();
    assert_eq!(tagged["x"], plain["x"]);
    assert_eq!(tagged["f_d"], plain["f_d"]);
}

#[test]
fn a_users_slot_replaces_the_equation() {
    // m x'' = -k x - w v is a damped oscillator with a known solution.
    let mut sim = Simulation::with_slots(Damped, (Linear,)).unwrap();
    sim.set_weights(&[0.6]).unwrap();
    let sol = sim
        .simulate(0.0, 3.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    let (k, m, w) = (4.0f64, 1.5f64, 0.6f64);
    let (alpha, omega) = (w / (2.0 * m), (k / m - (w / (2.0 * m)).powi(2)).sqrt());
    let exact =
        |t: f64| (-alpha * t).exp() * ((omega * t).cos() + alpha / omega * (omega * t).sin());
    assert!((sol.at("x", 3.0).unwrap() - exact(3.0)).abs() < 1e-8);
    assert_eq!(sim.parameter_names()[3], "drag.w[1]");
}

#[test]
fn a_network_and_a_residual_network_fill_the_slot() {
    let net = Mlp::new(&[2, 4, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(5);
    let theta = net.initial_weights();
    let x = [0.3, -1.2];
    let mut p = [0.0; 3];
    Damped.resolve_parameters(&[None; 3], &mut p);
    let mut pw = p.to_vec();
    pw.extend(&theta);
    let mut f_net = [0.0];
    net.eval(&[p[1], x[1]], &theta, &mut f_net);
    let physics = p[1] * x[1] * (1.0 + 0.1 * x[1] * x[1]);
    let accel = |f_d: f64| (-p[0] * x[0] - f_d) / p[2];

    let mut d = [0.0; 2];
    Damped
        .derivatives(0.0, &x, &pw, &(net.clone(),), &mut d)
        .unwrap();
    assert_eq!(d[1], accel(f_net[0]));
    Damped
        .derivatives(0.0, &x, &pw, &(Residual(net.clone()),), &mut d)
        .unwrap();
    assert_eq!(d[1], accel(physics + f_net[0]));
    // The weights must be passed: without them it is a dimension error.
    assert!(Damped.derivatives(0.0, &x, &p, &(net,), &mut d).is_err());
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    let net = Mlp::new(&[2, 4, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(5);
    vjp_check::check(&DampedPlain, &(), 1);
    vjp_check::check(&Damped, &(), 2);
    vjp_check::check(&Damped, &(Linear,), 3);
    vjp_check::check(&Damped, &(net.clone(),), 4);
    vjp_check::check(&Damped, &(Residual(net),), 5);
}
