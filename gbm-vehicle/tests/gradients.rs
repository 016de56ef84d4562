//! Gradients of a 32-checkpoint MSE of the DSL vehicle (maneuver p1) by
//! chunked forward mode, against central finite differences.

use gbm_vehicle::experiment::{SPAN, configure, options};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::{CheckpointMse, Method, Model, Options, Simulation, Wrt, solve};

const RTOL: f64 = 1e-10;
const ATOL: f64 = 1e-12;

fn checkpoints() -> Vec<f64> {
    (1..=32).map(|k| 10.0 / 32.0 * k as f64).collect()
}

fn state(name: &str) -> usize {
    VehicleReference::STATES
        .iter()
        .position(|s| *s == name)
        .unwrap()
}

/// The MSE over x, y against the reference trajectory shifted by +0.5 m.
fn setup() -> (Simulation<VehicleReference>, Options, CheckpointMse) {
    let maneuver = Maneuver::P1;
    let mut sim = Simulation::new(VehicleReference);
    configure(&mut sim, &maneuver).unwrap();
    let opts = options(&maneuver, RTOL, ATOL, 0.05).dense(false);
    let ts = checkpoints();
    let reference = solve(
        sim.model(),
        &(),
        &sim.parameters(),
        &sim.initial_state(SPAN.0).unwrap(),
        SPAN.0,
        SPAN.1,
        &opts.clone().saveat(ts.clone()),
    )
    .unwrap();
    let names = ["x", "y"];
    let targets = (0..ts.len())
        .map(|k| {
            names
                .iter()
                .map(|&s| reference.saved(k)[state(s)] + 0.5)
                .collect()
        })
        .collect();
    let loss = CheckpointMse::new(&names, ts, targets).unwrap();
    (sim, opts, loss)
}

fn gradient(
    sim: &Simulation<VehicleReference>,
    opts: &Options,
    wrt: &Wrt,
    loss: &CheckpointMse,
    method: Method,
) -> modia_runtime::Gradient {
    sim.problem(SPAN.0, SPAN.1, opts)
        .unwrap()
        .gradient(loss, wrt, method)
        .unwrap()
}

#[test]
fn vehicle_mse_gradient_matches_central_differences() {
    let (sim, opts, loss) = setup();
    let names = ["m", "I_z", "B", "C", "D", "v0"];
    let g = gradient(&sim, &opts, &Wrt::params(&names), &loss, Method::Auto);
    assert_eq!(g.method, Method::Forward { width: 8 });
    assert_eq!(g.passes, 1, "6 directions fit one chunk of 8");
    assert!((g.value - 0.25).abs() < 1e-6, "loss {}", g.value);
    let p = sim.parameters();
    let mut worst: f64 = 0.0;
    for (j, name) in names.iter().enumerate() {
        let i = VehicleReference::PARAMETERS
            .iter()
            .position(|s| s == name)
            .unwrap();
        let h = 1e-5 * p[i].abs();
        let loss_at = |v: f64| {
            let mut at = sim.clone();
            at.set(name, v).unwrap();
            gradient(&at, &opts, &Wrt::default(), &loss, Method::Auto).value
        };
        let fd = (loss_at(p[i] + h) - loss_at(p[i] - h)) / (2.0 * h);
        let rel = (g.gradient[j] - fd).abs() / fd.abs();
        println!(
            "d loss / d {name:4} = {:+.10e} (FD {fd:+.10e}, rel {rel:.1e})",
            g.gradient[j]
        );
        worst = worst.max(rel);
        assert!(
            rel < 1e-5,
            "{name}: forward mode {} vs FD {fd}",
            g.gradient[j]
        );
    }
    println!("worst relative difference {worst:.1e}");
}

#[test]
fn vehicle_passes_of_different_widths_agree_to_the_tolerance() {
    let (sim, opts, loss) = setup();
    let wrt = Wrt::params(&["m", "I_z", "B", "C", "D", "v0"]);
    let run2 = gradient(&sim, &opts, &wrt, &loss, Method::Forward { width: 2 });
    let run8 = gradient(&sim, &opts, &wrt, &loss, Method::Forward { width: 8 });
    assert_eq!((run2.passes, run8.passes), (3, 1));
    println!(
        "value spread over 3 passes: {:e}; steps per pass {:?}",
        run2.value_spread,
        run2.pass_stats
            .iter()
            .map(|s| s.accepted_steps)
            .collect::<Vec<_>>()
    );
    assert!(run2.value_spread < 1e-7);
    assert_eq!(run2.value, run8.value, "both the loss of the f64 solve");
    for (a, b) in run2.gradient.iter().zip(&run8.gradient) {
        assert!((a - b).abs() <= 1e-6 * b.abs(), "{a} vs {b}");
    }
}

/// At the paper's tolerances (rtol 1e-3, atol 1e-6) the forward-mode
/// gradient stays within 1e-2 of the tight-tolerance gradient, with Tsit5
/// and with Rodas4, because the error norm controls the partials too.
#[test]
fn paper_tolerance_gradients_agree_with_tight_ones() {
    use modia_runtime::Solver;
    let (sim, tight, loss) = setup();
    let wrt = Wrt::params(&["m", "I_z", "B", "C", "D", "v0"]);
    let grad = |opts: &Options| gradient(&sim, opts, &wrt, &loss, Method::Forward { width: 8 });
    let reference = grad(&tight);
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let loose = grad(&tight.clone().rtol(1e-3).atol(1e-6).solver(solver));
        for (k, (a, b)) in loose.gradient.iter().zip(&reference.gradient).enumerate() {
            let err = (a - b).abs() / b.abs();
            assert!(
                err < 1e-2,
                "{solver:?}: d/d{:?} = {a}, tight {b} (rel {err:e})",
                loose.directions[k]
            );
        }
    }
}
