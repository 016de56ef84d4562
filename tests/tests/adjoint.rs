//! The adjoint gradient through slots in series: one slot reads the
//! other's output, a network replaces one and corrects the physics of the
//! other, and the gradient with respect to every weight, parameter and
//! initial value is forward mode's on the same steps.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Residual};
use modia_runtime::{CheckpointMse, ErrorNorm, Method, Model, Options, Simulation, Wrt, model};

model! {
    /// An oscillator whose restoring force passes through two slots: `u`
    /// from the position, then `f` from `u` and the velocity.
    pub model Chained {
        param a = 0.8, b = 1.3;
        var x(init = 1.0), v(init = 0.0), u, f;
        equations {
            der(x) = v;
            #[replace_with_ann(first)]
            u = a * x;
            #[replace_with_ann(second)]
            f = b * u * u - v;
            der(v) = -f - u;
        }
    }
}

fn net(inputs: usize, seed: u64) -> Mlp {
    Mlp::new(&[inputs, 5, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(seed)
}

#[test]
fn slots_in_series_are_differentiated_as_forward_mode_does() {
    let s = Chained.structure();
    assert_eq!(s.slot("first").unwrap().inputs, ["a", "x"]);
    assert_eq!(s.slot("second").unwrap().inputs, ["b", "u", "v"]);
    let sim = Simulation::with_slots(Chained, (net(2, 1), Residual(net(3, 2)))).unwrap();
    let n_params = sim.parameters().len();
    let loss = CheckpointMse::new(
        &["x", "v"],
        vec![0.5, 1.1, 2.0, 3.0],
        vec![vec![0.5, -0.5]; 4],
    )
    .unwrap();
    let wrt = Wrt::param_range(0..n_params).and(Wrt::init(&["x", "v"]));
    let opts = Options::default()
        .rtol(1e-7)
        .error_norm(ErrorNorm::ValuesOnly);
    let prob = sim.problem(0.0, 3.0, &opts).unwrap();
    let run = |method| prob.gradient(&loss, &wrt, method).unwrap();
    let (a, f) = (run(Method::Adjoint), run(Method::Forward { width: 16 }));
    assert_eq!(a.gradient.len(), 2 + 21 + 26 + 2);
    let scale = f.gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    for (j, (ga, gf)) in a.gradient.iter().zip(&f.gradient).enumerate() {
        assert!(
            (ga - gf).abs() <= 1e-10 * scale,
            "{}: adjoint {ga}, forward {gf}",
            sim.parameter_names()
                .get(j)
                .map_or("an initial value", |n| n)
        );
    }
    // a and b reach the loss only as the networks' inputs (and b through
    // the physics under the residual network).
    assert!(
        a.gradient[..2].iter().all(|g| g.abs() > 1e-8),
        "{:?}",
        &a.gradient[..2]
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Chained, &(), 1);
    vjp_check::check(&Chained, &(net(2, 1), Residual(net(3, 2))), 2);
}
