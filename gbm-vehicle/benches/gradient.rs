//! Gradient of a 32-checkpoint MSE (x, y at 10/32·k s against the reference
//! shifted by +0.5 m) of the DSL vehicle on maneuver p1 at rtol 1e-6, with
//! respect to 10 physical parameters, by chunked forward mode and by the
//! adjoint; against the `f64` solve of the same problem. Chunk widths 4, 8
//! and 16 and the adjoint are compared, for these 10 directions and for all
//! 22 parameters. A forward-mode gradient includes the `f64` solve that
//! gives its value, run beside the passes.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::experiment::{SPAN, configure, options};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::{
    CheckpointMse, Gradient, Method, Model, Options, SensitivityProblem, Simulation, Wrt, solve,
};
use std::hint::black_box;
use std::time::Instant;

const PHYSICAL: [&str; 10] = ["m", "I_z", "l_F", "l_R", "h", "I_wF", "I_wR", "B", "C", "D"];

fn setup() -> (Simulation<VehicleReference>, Options, CheckpointMse) {
    let maneuver = Maneuver::P1;
    let mut sim = Simulation::new(VehicleReference);
    configure(&mut sim, &maneuver).expect("p1 parameters exist");
    let (p, x0) = (
        sim.parameters(),
        sim.initial_state(SPAN.0).expect("the vehicle starts"),
    );
    let ts: Vec<f64> = (1..=32).map(|k| 10.0 / 32.0 * k as f64).collect();
    let opts = options(&maneuver, 1e-6, 1e-8, 0.05)
        .dense(false)
        .saveat(ts.clone());
    let reference = solve(sim.model(), &(), &p, &x0, SPAN.0, SPAN.1, &opts).expect("p1 solves");
    let names = ["x", "y"];
    let targets = (0..ts.len())
        .map(|k| {
            names
                .iter()
                .map(|s| {
                    let i = VehicleReference::STATES.iter().position(|n| n == s);
                    reference.saved(k)[i.expect("x and y are states")] + 0.5
                })
                .collect()
        })
        .collect();
    let loss = CheckpointMse::new(&names, ts, targets).expect("a valid loss");
    (sim, opts, loss)
}

/// The gradient of the problem by `method`.
fn run(
    prob: &SensitivityProblem<'_, VehicleReference, ()>,
    method: Method,
    loss: &CheckpointMse,
    wrt: &Wrt,
) -> Gradient {
    black_box(
        prob.gradient(black_box(loss), wrt, method)
            .expect("the gradient exists"),
    )
}

fn forward(width: usize) -> Method {
    Method::Forward { width }
}

fn bench_gradient(c: &mut Criterion) {
    assert_eq!(VehicleReference::STATES.len(), 8);
    let (sim, opts, loss) = setup();
    let (p, x0) = (
        sim.parameters(),
        sim.initial_state(SPAN.0).expect("the vehicle starts"),
    );
    let prob = sim.problem(SPAN.0, SPAN.1, &opts).expect("a valid span");
    let ten = Wrt::params(&PHYSICAL);
    let all = Wrt::all_params();
    // Quick, fixed-budget timings for the summary (criterion prints its own).
    let time = |f: &dyn Fn()| {
        f();
        let reps = 20;
        let start = Instant::now();
        for _ in 0..reps {
            f();
        }
        start.elapsed().as_secs_f64() / reps as f64
    };
    let f64_time = time(&|| {
        solve(
            &VehicleReference,
            &(),
            black_box(&p),
            &x0,
            SPAN.0,
            SPAN.1,
            &opts,
        )
        .expect("solves");
    });
    let f64_steps = solve(&VehicleReference, &(), &p, &x0, SPAN.0, SPAN.1, &opts)
        .expect("solves")
        .stats()
        .accepted_steps;
    println!(
        "f64 solve: {:.3} ms, {f64_steps} accepted steps",
        f64_time * 1e3
    );
    // Steps a pass needs for each single direction (Dual64): the error norm
    // includes the partials, so some directions cost more steps than others.
    let single: Vec<String> = (0..p.len())
        .map(|i| {
            let g = run(&prob, forward(1), &loss, &Wrt::param_range(i..i + 1));
            format!(
                "{}:{}",
                VehicleReference::PARAMETERS[i],
                g.pass_stats[0].accepted_steps
            )
        })
        .collect();
    println!(
        "accepted steps with one seeded direction: {}",
        single.join(" ")
    );
    for (label, wrt) in [("10 params", &ten), ("22 params", &all)] {
        for (n, t, g) in [
            (
                4,
                time(&|| drop(run(&prob, forward(4), &loss, wrt))),
                run(&prob, forward(4), &loss, wrt),
            ),
            (
                8,
                time(&|| drop(run(&prob, forward(8), &loss, wrt))),
                run(&prob, forward(8), &loss, wrt),
            ),
            (
                16,
                time(&|| drop(run(&prob, forward(16), &loss, wrt))),
                run(&prob, forward(16), &loss, wrt),
            ),
        ] {
            let steps: Vec<usize> = g.pass_stats.iter().map(|s| s.accepted_steps).collect();
            println!(
                "{label}, N = {n:2}: {:.3} ms per gradient = {:.1} × the f64 solve; \
                 {} passes, accepted steps {steps:?}, {:.2} µs per step, value spread {:.1e}",
                t * 1e3,
                t / f64_time,
                g.passes,
                t * 1e6 / steps.iter().sum::<usize>() as f64,
                g.value_spread
            );
        }
        let t = time(&|| drop(run(&prob, Method::Adjoint, &loss, wrt)));
        let (g, forward) = (
            run(&prob, Method::Adjoint, &loss, wrt),
            run(&prob, forward(8), &loss, wrt),
        );
        let scale = forward.gradient.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = g
            .gradient
            .iter()
            .zip(&forward.gradient)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "{label}, adjoint: {:.3} ms per gradient = {:.1} × the f64 solve; {} steps; max |adjoint − forward| / max |forward| = {:.1e}",
            t * 1e3,
            t / f64_time,
            g.stats.accepted_steps,
            diff / scale
        );
    }
    c.bench_function("p1 rtol 1e-6: f64 solve at 32 checkpoints", |b| {
        b.iter(|| {
            solve(
                &VehicleReference,
                &(),
                black_box(&p),
                &x0,
                SPAN.0,
                SPAN.1,
                &opts,
            )
        })
    });
    c.bench_function("p1 rtol 1e-6: gradient of the MSE, 10 params, N = 8", |b| {
        b.iter(|| run(&prob, forward(8), &loss, &ten))
    });
    c.bench_function("p1 rtol 1e-6: gradient of the MSE, 10 params, N = 4", |b| {
        b.iter(|| run(&prob, forward(4), &loss, &ten))
    });
    c.bench_function(
        "p1 rtol 1e-6: gradient of the MSE, 10 params, N = 16",
        |b| b.iter(|| run(&prob, forward(16), &loss, &ten)),
    );
    c.bench_function(
        "p1 rtol 1e-6: gradient of the MSE, 10 params, adjoint",
        |b| b.iter(|| run(&prob, Method::Adjoint, &loss, &ten)),
    );
}

criterion_group!(benches, bench_gradient);
criterion_main!(benches);
