//! Robertson's stiff chemical kinetics to t = 1e4 at rtol 1e-6: Rodas4's
//! time per solve and steps (Tsit5's step count is printed for comparison),
//! and beside it in the same run the gradient of a loss of the final state
//! with respect to k1..k3 by the Rodas4 adjoint (target: at most 5× the
//! primal solve).

use criterion::{Criterion, criterion_group, criterion_main};
use modia_runtime::{CheckpointMse, Method, Options, Simulation, Solver, Wrt, model, solve};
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
    // The loss: squared deviations of y(1e4) from values near the solution.
    let loss = CheckpointMse::new(&["y1", "y2", "y3"], vec![1e4], vec![vec![0.02, 8e-8, 0.98]])
        .expect("a valid loss");
    let wrt = Wrt::params(&["k1", "k2", "k3"]);
    let sim = Simulation::new(Robertson);
    let prob = sim.problem(0.0, 1e4, &opts).expect("a valid span");
    let adjoint = || {
        prob.gradient(&loss, &wrt, Method::Adjoint)
            .expect("the adjoint runs")
    };
    let g = adjoint();
    println!(
        "Rodas4 adjoint: loss {:e}, gradient {:?}, {:?}",
        g.value, g.gradient, g.stats
    );
    let mut group = c.benchmark_group("Robertson to 1e4, Rodas4 rtol 1e-6");
    group.bench_function("primal solve", |b| {
        b.iter(|| {
            solve(&Robertson, &(), black_box(&p), &x0, 0.0, 1e4, &opts).expect("Robertson solves")
        })
    });
    group.bench_function("adjoint gradient w.r.t. k1..k3", |b| b.iter(adjoint));
    group.finish();
}

criterion_group!(benches, bench_robertson);
criterion_main!(benches);
