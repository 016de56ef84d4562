//! One training step of the grey-box vehicle by the library's `Trainer`
//! (Adam, gradients by the adjoint, rtol 1e-3, at the fitted weights): on
//! the paper's horizon of p1 (32 checkpoints, 232 weights) and on three
//! experiments at once (p1, p2, p3, their gradients in parallel), each on
//! rayon pools of 1 and 2 threads, so that the parallel speed-up reads off
//! one run. A run of one step is two evaluations (before and after the
//! step) and the step.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::Maneuver;
use gbm_vehicle::grey_box::{checkpoints, fitted_theta, paper_loss, simulation};
use modia_runtime::train::{Adam, Dataset, Experiment, Schedule, Settings, Trainer};
use modia_runtime::{Method, Options, Wrt};

/// The maneuver's reference x and y at the paper's checkpoints, with its
/// parameters as overrides.
fn experiment(name: &str, m: &Maneuver) -> Experiment {
    let loss = paper_loss(m, checkpoints()).expect("reference");
    let names: Vec<&str> = loss.names().iter().map(String::as_str).collect();
    let overrides = [
        ("delta_max", m.delta_max),
        ("T_turn", m.turn_time),
        ("S_switch", m.switch_time),
        ("O_oncoming", m.oncoming_time),
        ("T_F", m.torque_front),
    ];
    let mut e = Experiment::new(name, &names, loss.times().to_vec(), loss.targets().to_vec())
        .expect("an experiment");
    for (p, v) in overrides {
        e = e.with_parameter(p, v).expect("finite");
    }
    e
}

fn bench(c: &mut Criterion) {
    let maneuvers = [
        ("p1", Maneuver::P1),
        ("p2", Maneuver::P2),
        ("p3", Maneuver::P3),
    ];
    let one = Dataset::new(vec![experiment("p1", &Maneuver::P1)]).expect("dataset");
    let three =
        Dataset::new(maneuvers.iter().map(|(n, m)| experiment(n, m)).collect()).expect("dataset");
    let mut stops: Vec<f64> = maneuvers
        .iter()
        .flat_map(|(_, m)| m.breakpoints(10.0))
        .collect();
    stops.sort_by(f64::total_cmp);
    let opts = Options::default().rtol(1e-3).atol(1e-6).tstops(stops);
    let sim = simulation(&Maneuver::P1, &fitted_theta()).expect("grey box");
    let wrt = Wrt::param_range(sim.slot_weights("fxz").expect("slot"));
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
