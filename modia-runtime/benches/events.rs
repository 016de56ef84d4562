//! The cost of events: a bouncing ball through 20 bounces (each impact
//! located, retaken and restarted) beside the same free fall without the
//! `when` clause over the same span, in one run; the difference divided by
//! the events is the time per event.

use criterion::{Criterion, criterion_group, criterion_main};
use modia_runtime::{Model, Options, model, solve};
use std::hint::black_box;

model! {
    /// The bouncing ball.
    model Ball {
        param g = 9.81, e = 0.9;
        var h(init = 1.0), v(init = 0.0);
        equations {
            der(h) = v;
            der(v) = -g;
            when h < 0 { reinit(v, -e * pre(v)); }
        }
    }

    /// The same fall without the floor.
    model Fall {
        param g = 9.81;
        var h(init = 1.0), v(init = 0.0);
        equations { der(h) = v; der(v) = -g; }
    }
}

/// The end of the 20th flight after impact (closed form).
fn twenty_bounces() -> f64 {
    let (g, e) = (9.81f64, 0.9f64);
    let t1 = (2.0f64 / g).sqrt();
    let mut t = t1;
    let mut u = e * g * t1;
    for _ in 1..20 {
        t += 2.0 * u / g;
        u *= e;
    }
    t + u / g
}

fn bench_events(c: &mut Criterion) {
    let end = twenty_bounces();
    let opts = Options::default().rtol(1e-8).dense(false).saveat(vec![end]);
    let x0 = [1.0, 0.0, 0.0];
    let ball = || solve(&Ball, &(), &[9.81, 0.9], &x0, 0.0, end, &opts).expect("the ball bounces");
    let fall = || solve(&Fall, &(), &[9.81], &x0[..2], 0.0, end, &opts).expect("it falls");
    let traj = ball();
    assert_eq!(Ball::STATES.len(), 3);
    println!(
        "ball: {} events, {:?}; free fall: {:?}",
        traj.events().len(),
        traj.stats(),
        fall().stats()
    );
    let mut group = c.benchmark_group("events");
    group.bench_function("ball 20 bounces", |b| b.iter(|| black_box(ball())));
    group.bench_function("free fall, same span", |b| b.iter(|| black_box(fall())));
    group.finish();
}

criterion_group!(benches, bench_events);
criterion_main!(benches);
