//! Robertson's stiff chemical kinetics to t = 1e4 at rtol 1e-6: Rodas4's
//! time per solve and steps (Tsit5's step count is printed for comparison).

use criterion::{Criterion, criterion_group, criterion_main};
use modia_runtime::{Options, Solver, model, solve};
use std::hint::black_box;

model! {
    /// Robertson (1966): k1 = 0.04, k2 = 3e7, k3 = 1e4.
    model Robertson {
        param k1 = 0.04, k2 = 3e7, k3 = 1e4;
        var y1(init = 1.0), y2(init = 0.0), y3(init = 0.0);
        equations {
            der(y1) = -k1 * y1 + k3 * y2 * y3;
            der(y2) = k1 * y1 - k3 * y2 * y3 - k2 * y2 * y2;
            der(y3) = k2 * y2 * y2;
        }
    }
}

fn bench_robertson(c: &mut Criterion) {
    let p = [0.04, 3e7, 1e4];
    let x0 = [1.0, 0.0, 0.0];
    let opts = Options::default()
        .rtol(1e-6)
        .atol(1e-10)
        .solver(Solver::Rodas4)
        .dense(false)
        .saveat(vec![1e4]);
    let stats = solve(&Robertson, &(), &p, &x0, 0.0, 1e4, &opts)
        .expect("Robertson solves")
        .stats();
    println!("Robertson to 1e4, Rodas4 rtol 1e-6: {stats:?}");
    let explicit = opts
        .clone()
        .solver(Solver::Tsit5)
        .max_steps(10_000_000)
        .saveat(vec![40.0]);
    match solve(&Robertson, &(), &p, &x0, 0.0, 40.0, &explicit) {
        Ok(t) => println!("Tsit5 to t = 40 only: {:?}", t.stats()),
        Err(e) => println!("Tsit5 to t = 40: {e}"),
    }
    c.bench_function("Robertson to 1e4: Rodas4 rtol 1e-6", |b| {
        b.iter(|| {
            solve(&Robertson, &(), black_box(&p), &x0, 0.0, 1e4, &opts).expect("Robertson solves")
        })
    });
}

criterion_group!(benches, bench_robertson);
criterion_main!(benches);
