//! The adjoint gradient of the paper's loss on the grey-box vehicle: the
//! same numbers as forward mode on the same steps, for the network's 232
//! weights, physical parameters and a user's slot without backpropagation;
//! at the paper's tolerances close to a tight-tolerance gradient.

mod common;

use common::relative_distance;
use gbm_vehicle::experiment::options;
use gbm_vehicle::grey_box::{checkpoints, fitted_theta, paper_loss, paper_network, simulation};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::{
    CheckpointMse, ErrorNorm, Gradient, Method, Options, Scalar, Simulation, Slot, Slots, Weights,
    Wrt,
};

/// The gradient of `loss` over [0, 10] s by `method`.
fn gradient_of<S: Slots + Sync>(
    method: Method,
    sim: &Simulation<VehicleReference, S>,
    opts: &Options,
    wrt: &Wrt,
    loss: &CheckpointMse,
) -> Gradient {
    let g = sim
        .problem(0.0, 10.0, opts)
        .unwrap()
        .gradient(loss, wrt, method)
        .unwrap();
    assert!(method == Method::Auto || g.method == method);
    g
}

/// Adjoint and forward-mode gradients of `loss` over [0, 10] s.
fn both<S: Slots + Sync>(
    sim: &Simulation<VehicleReference, S>,
    opts: &Options,
    wrt: &Wrt,
    loss: &CheckpointMse,
) -> (Gradient, Gradient) {
    (
        gradient_of(Method::Adjoint, sim, opts, wrt, loss),
        gradient_of(Method::Forward { width: 16 }, sim, opts, wrt, loss),
    )
}

/// Largest difference relative to the largest entry.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn the_weight_and_parameter_gradient_is_forward_modes_on_the_same_steps() {
    let loss = paper_loss(&Maneuver::P1, checkpoints()).unwrap();
    for theta in [fitted_theta(), paper_network(0).initial_weights()] {
        let sim = simulation(VehicleReference, &Maneuver::P1, &theta).unwrap();
        let wrt = Wrt::param_range(sim.slot_weights("fxz").unwrap())
            .and(Wrt::params(&["m", "h", "I_z"]))
            .and(Wrt::init(&["xdot", "omega_F"]));
        let values_only =
            options(&Maneuver::P1, 1e-6, 1e-9, 0.05).error_norm(ErrorNorm::ValuesOnly);
        // On the same (fixed) steps the two are one derivative, to rounding.
        let fixed = values_only.clone().adaptive(false).initial_step(0.01);
        let (a, f) = both(&sim, &fixed, &wrt, &loss);
        assert_eq!(a.gradient.len(), 232 + 3 + 2);
        assert_eq!(a.value, f.value);
        let d = relative_difference(&a.gradient, &f.gradient);
        assert!(
            d < 1e-10,
            "fixed steps: adjoint and forward differ by {d:e}"
        );
        // Adaptive: forward mode's dual passes round their values a little
        // differently from the f64 solve, so their step sizes differ in the
        // last digits (seen: 2.8e-9 apart).
        let (a, f) = both(&sim, &values_only, &wrt, &loss);
        assert_eq!(a.value, f.value);
        let d = relative_difference(&a.gradient, &f.gradient);
        assert!(d < 1e-7, "adaptive: adjoint and forward differ by {d:e}");
    }
}

#[test]
fn at_the_papers_tolerances_the_adjoint_is_close_to_a_tight_gradient() {
    let loss = paper_loss(&Maneuver::P1, checkpoints()).unwrap();
    let sim = simulation(VehicleReference, &Maneuver::P1, &fitted_theta()).unwrap();
    let wrt = Wrt::param_range(sim.slot_weights("fxz").unwrap());
    let tight = options(&Maneuver::P1, 1e-8, 1e-10, 0.05);
    let (_, reference) = both(&sim, &tight, &wrt, &loss);
    let error = |norm_kind: ErrorNorm| {
        let opts = options(&Maneuver::P1, 1e-3, 1e-6, 0.05).error_norm(norm_kind);
        let loose = gradient_of(Method::Adjoint, &sim, &opts, &wrt, &loss);
        relative_distance(&loose.gradient, &reference.gradient)
    };
    // Steps that keep the probe direction accurate (seen: 4.5e-3, 357 steps).
    let rel = error(ErrorNorm::WithPartials);
    assert!(rel < 1e-2, "relative gradient error {rel:e}");
    // Steps chosen for the values alone (257) leave the sensitivities
    // unstable near 8.4 s: the gradient is useless (seen: 3e10).
    let values_only = error(ErrorNorm::ValuesOnly);
    assert!(values_only > 1.0, "relative gradient error {values_only:e}");
}

/// A slot without backpropagation: the normal loads as an affine map of
/// the inputs, so the adjoint uses [`Slot::vjp`]'s forward-mode
/// default.
struct Affine;

impl Slot for Affine {
    fn n_inputs(&self) -> usize {
        9
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn n_weights(&self) -> usize {
        20
    }
    fn needs_physics(&self) -> bool {
        true
    }
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        for (o, out) in outputs.iter_mut().enumerate() {
            let row = weights.part(o * 10..o * 10 + 10);
            *out += inputs
                .iter()
                .enumerate()
                .fold(row.at(9), |s, (i, &x)| s + row.at(i) * x * x);
        }
    }
}

#[test]
fn a_users_slot_is_differentiated_through_its_forward_mode_default() {
    let mut sim = Simulation::with_slots(VehicleReference, (Affine,)).unwrap();
    let w: Vec<f64> = (0..20).map(|k| 0.5 * ((k * 7 % 11) as f64 - 5.0)).collect();
    sim.set_weights(&w).unwrap();
    gbm_vehicle::experiment::configure(&mut sim, &Maneuver::P1).unwrap();
    let loss = paper_loss(&Maneuver::P1, checkpoints()).unwrap();
    let opts = options(&Maneuver::P1, 1e-6, 1e-9, 0.05).error_norm(ErrorNorm::ValuesOnly);
    let (a, f) = both(
        &sim,
        &opts,
        &Wrt::param_range(sim.slot_weights("fxz").unwrap()),
        &loss,
    );
    assert!(a.gradient.iter().all(|g| g.abs() > 0.0));
    let d = relative_difference(&a.gradient, &f.gradient);
    assert!(d < 1e-9, "adjoint and forward differ by {d:e}");
}

#[test]
fn the_adjoint_converges_as_the_tolerance_tightens() {
    // Forward mode stops with a step-size underflow at rtol 1e-9 here (a
    // ReLU unit switching near 1.0065 s, see grey_box.rs); the adjoint's
    // single probe direction does not, and its gradient settles.
    let loss = paper_loss(&Maneuver::P1, checkpoints()).unwrap();
    let sim = simulation(VehicleReference, &Maneuver::P1, &fitted_theta()).unwrap();
    let wrt = Wrt::param_range(sim.slot_weights("fxz").unwrap());
    let at = |rtol: f64| {
        let opts = options(&Maneuver::P1, rtol, rtol * 1e-2, 0.05);
        gradient_of(Method::Adjoint, &sim, &opts, &wrt, &loss).gradient
    };
    let (g8, g9, g10) = (at(1e-8), at(1e-9), at(1e-10));
    // Seen: 9.0e-8 at rtol 1e-8, 1.5e-9 at 1e-9 (relative to rtol 1e-10).
    let (coarse, fine) = (relative_distance(&g8, &g10), relative_distance(&g9, &g10));
    assert!(
        fine < 1e-7 && fine < coarse,
        "1e-8: {coarse:e}, 1e-9: {fine:e}"
    );
}

#[test]
fn auto_takes_the_adjoint_for_the_weights_and_forward_mode_for_the_physics() {
    let sim = simulation(VehicleReference, &Maneuver::P1, &fitted_theta()).unwrap();
    let prob = sim
        .problem(0.0, 10.0, &options(&Maneuver::P1, 1e-3, 1e-6, 0.05))
        .unwrap();
    let weights = Wrt::param_range(sim.slot_weights("fxz").unwrap());
    let physics = Wrt::params(&["m", "h", "I_z", "B", "C", "D", "v0"]);
    let on_two_threads = |wrt: &Wrt| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| prob.resolve(Method::Auto, wrt).unwrap())
    };
    // 232 weights: forward 8 rounds of 16 lanes, 1.5·8·3.1 = 37; the
    // adjoint 1.5·(1.5 + 3.1 + 1) = 8.4.
    assert_eq!(on_two_threads(&weights), Method::Adjoint);
    // 7 physical parameters: one pass of 8, 1.5·2.3 = 3.5; the adjoint
    // needs two 16-lane evaluations (8 states + 2 outputs + 7), 11.6.
    assert_eq!(on_two_threads(&physics), Method::Forward { width: 8 });
    let loss = paper_loss(&Maneuver::P1, checkpoints()).unwrap();
    let g = prob.gradient(&loss, &weights, Method::Auto).unwrap();
    assert_eq!(g.method, prob.resolve(Method::Auto, &weights).unwrap());
}
