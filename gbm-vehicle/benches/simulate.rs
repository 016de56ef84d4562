//! One 15 s simulation of maneuver p1 with Tsit5 at rtol 1e-6, atol 1e-8,
//! saving every 0.05 s: the solver core on the generated model, and the
//! user-facing `Simulation::simulate` that also observes every variable.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::Maneuver;
use gbm_vehicle::experiment::{SPAN, options, simulation};
use modia_runtime::solve;
use std::hint::black_box;

fn bench_simulate(c: &mut Criterion) {
    let maneuver = Maneuver::P1;
    let sim = simulation(&maneuver).expect("p1 parameters exist");
    let opts = options(&maneuver, 1e-6, 1e-8, 0.05).dense(false);
    let (p, x0) = (
        sim.parameters(),
        sim.initial_state(SPAN.0).expect("the vehicle starts"),
    );
    let steps = solve(sim.model(), &(), &p, &x0, SPAN.0, SPAN.1, &opts)
        .expect("p1 solves")
        .stats();
    println!("p1 at rtol 1e-6: {steps:?}");
    c.bench_function(
        "p1 15 s Tsit5 rtol 1e-6: solve (states at 301 save points)",
        |b| {
            b.iter(|| {
                solve(
                    sim.model(),
                    &(),
                    black_box(&p),
                    black_box(&x0),
                    SPAN.0,
                    SPAN.1,
                    &opts,
                )
                .expect("p1 solves")
            })
        },
    );
    let dense = options(&maneuver, 1e-6, 1e-8, 0.05);
    c.bench_function(
        "p1 15 s Tsit5 rtol 1e-6: Simulation::simulate (all 39 signals, dense output)",
        |b| {
            b.iter(|| {
                sim.simulate(SPAN.0, SPAN.1, black_box(&dense))
                    .expect("p1 solves")
            })
        },
    );
}

criterion_group!(benches, bench_simulate);
criterion_main!(benches);
