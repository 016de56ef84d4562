//! Gradients of a 32-checkpoint MSE of the DSL vehicle (maneuver p1) by
//! chunked forward mode, against central finite differences.

use gbm_vehicle::experiment::{SPAN, options, simulation};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::sensitivity::gradient::{CheckpointMse, Wrt, gradient, gradient_chunked};
use modia_runtime::{Model, Options, solve};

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

fn param(name: &str) -> usize {
    VehicleReference::PARAMETERS
        .iter()
        .position(|s| *s == name)
        .unwrap()
}

/// The MSE over x, y against the reference trajectory shifted by +0.5 m.
fn setup() -> (Vec<f64>, Options, CheckpointMse) {
    let maneuver = Maneuver::P1;
    let sim = simulation(&maneuver).unwrap();
    let p = sim.parameters();
    let opts = options(&maneuver, RTOL, ATOL, 0.05).dense(false);
    let ts = checkpoints();
    let reference = solve(
        sim.model(),
        &(),
        &p,
        &sim.initial_state(),
        SPAN.0,
        SPAN.1,
        &opts.clone().saveat(ts.clone()),
    )
    .unwrap();
    let states = vec![state("x"), state("y")];
    let targets = (0..ts.len())
        .map(|k| {
            states
                .iter()
                .map(|&s| reference.saved(k)[s] + 0.5)
                .collect()
        })
        .collect();
    let loss = CheckpointMse::new(ts, states, targets).unwrap();
    (p, opts, loss)
}

fn loss_at(p: &[f64], opts: &Options, loss: &CheckpointMse) -> f64 {
    let n = VehicleReference::STATES.len();
    gradient(
        &VehicleReference,
        &(),
        p,
        &vec![None; n],
        SPAN.0,
        SPAN.1,
        opts,
        &Wrt::default(),
        loss,
    )
    .unwrap()
    .value
}

#[test]
fn vehicle_mse_gradient_matches_central_differences() {
    let (p, opts, loss) = setup();
    let names = ["m", "I_z", "B", "C", "D", "v0"];
    let n = VehicleReference::STATES.len();
    let g = gradient(
        &VehicleReference,
        &(),
        &p,
        &vec![None; n],
        SPAN.0,
        SPAN.1,
        &opts,
        &Wrt::params(&names),
        &loss,
    )
    .unwrap();
    assert_eq!(g.passes, 1, "6 directions fit one chunk of 8");
    assert!((g.value - 0.25).abs() < 1e-6, "loss {}", g.value);
    let mut worst: f64 = 0.0;
    for (j, name) in names.iter().enumerate() {
        let i = param(name);
        let h = 1e-5 * p[i].abs();
        let (mut up, mut down) = (p.clone(), p.clone());
        up[i] += h;
        down[i] -= h;
        let fd = (loss_at(&up, &opts, &loss) - loss_at(&down, &opts, &loss)) / (2.0 * h);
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
    let (p, opts, loss) = setup();
    let names = ["m", "I_z", "B", "C", "D", "v0"];
    let n = VehicleReference::STATES.len();
    let run2 = gradient_chunked::<_, _, _, 2>(
        &VehicleReference,
        &(),
        &p,
        &vec![None; n],
        SPAN.0,
        SPAN.1,
        &opts,
        &Wrt::params(&names),
        &loss,
    )
    .unwrap();
    let run8 = gradient_chunked::<_, _, _, 8>(
        &VehicleReference,
        &(),
        &p,
        &vec![None; n],
        SPAN.0,
        SPAN.1,
        &opts,
        &Wrt::params(&names),
        &loss,
    )
    .unwrap();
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
    let (p, tight, loss) = setup();
    let wrt = Wrt::params(&["m", "I_z", "B", "C", "D", "v0"]);
    let n = VehicleReference::STATES.len();
    let grad = |opts: &Options| {
        gradient(
            &VehicleReference,
            &(),
            &p,
            &vec![None; n],
            SPAN.0,
            SPAN.1,
            opts,
            &wrt,
            &loss,
        )
        .unwrap()
    };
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
