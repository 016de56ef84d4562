//! One training step of the grey-box vehicle by the library's `Trainer`
//! (Adam, gradients by the adjoint, rtol 1e-3, at the fitted weights): on
//! the paper's horizon of p1 (32 checkpoints, 232 weights) and on three
//! experiments at once (p1, p2, p3, their gradients in parallel), each on
//! rayon pools of 1 and 2 threads, so that the parallel speed-up reads off
//! one run. A run of one step is two evaluations (before and after the
//! step) and the step.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::Maneuver;
use gbm_vehicle::components::ComponentVehicle;
use gbm_vehicle::grey_box::{SLOT, fitted_theta, paper_experiment, simulation};
use modia_runtime::train::{Adam, Dataset, Schedule, Settings, Trainer};
use modia_runtime::{Method, Options, Wrt};

fn bench(c: &mut Criterion) {
    let maneuvers = [
        ("p1", Maneuver::P1),
        ("p2", Maneuver::P2),
        ("p3", Maneuver::P3),
    ];
    let one =
        Dataset::new(vec![paper_experiment("p1", &Maneuver::P1).expect("p1")]).expect("dataset");
    let three = Dataset::new(
        maneuvers
            .iter()
            .map(|(n, m)| paper_experiment(n, m).expect("reference"))
            .collect(),
    )
    .expect("dataset");
    let mut stops: Vec<f64> = maneuvers
        .iter()
        .flat_map(|(_, m)| m.breakpoints(10.0))
        .collect();
    stops.sort_by(f64::total_cmp);
    let opts = Options::default().rtol(1e-3).atol(1e-6).tstops(stops);
    let sim = simulation(ComponentVehicle, &Maneuver::P1, &fitted_theta()).expect("grey box");
    let wrt = Wrt::param_range(sim.slot_weights(SLOT).expect("slot"));
    let settings = Settings {
        method: Method::Adjoint,
        schedule: Schedule::Whole {
            iterations: 1,
            tolerance: 0.0,
        },
        ..Settings::default()
    };
    let mut group = c.benchmark_group("adam step");
    for (label, data) in [("p1", &one), ("p1+p2+p3", &three)] {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("a pool");
            group.bench_function(format!("{label}, {threads} thread(s)"), |b| {
                b.iter(|| {
                    pool.install(|| {
                        let mut s = sim.clone();
                        Trainer::new(&mut s, data, &wrt, &opts, Adam::new(0.01))
                            .settings(settings.clone())
                            .run()
                            .expect("one step")
                            .iterations
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
