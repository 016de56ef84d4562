//! The grey-box vehicle: the cost of the network in the right-hand side, and
//! the gradient of the paper's loss (32 checkpoints, x and y, [0, 10] s)
//! with respect to all 232 weights by chunked forward mode and by the
//! discrete adjoint, at the paper's tolerances (rtol 1e-3, atol 1e-6) and
//! at rtol 1e-6, at the seeded initial weights and at the fitted ones.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::grey_box::{checkpoints, fitted_theta, paper_loss, paper_network, simulation};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Method, Model, Scalar, Slot, Wrt, solve};
use std::hint::black_box;

const U: [f64; 8] = [28.0, 3.0, 0.2, 0.3, 50.0, 2.0, 95.0, 92.0];

fn bench_rhs(c: &mut Criterion) {
    let sim = simulation(&Maneuver::P1, &fitted_theta()).expect("grey box");
    let p = sim.parameters();
    let mut phys = p.clone();
    phys.truncate(VehicleReference::PARAMETERS.len());
    let mut dx = [0.0; 8];
    c.bench_function("grey-box rhs: reference (physics) f64", |b| {
        b.iter(|| {
            VehicleReference
                .derivatives(
                    black_box(1.3),
                    black_box(&U),
                    black_box(&phys),
                    &(),
                    &mut dx,
                )
                .unwrap()
        })
    });
    c.bench_function("grey-box rhs: 9-10-10-2 network f64", |b| {
        b.iter(|| {
            VehicleReference
                .derivatives(
                    black_box(1.3),
                    black_box(&U),
                    black_box(&p),
                    sim.slots(),
                    &mut dx,
                )
                .unwrap()
        })
    });
    bench_rhs_seeded::<8>(c, &sim, &p);
    bench_rhs_seeded::<16>(c, &sim, &p);
}

/// The grey-box right-hand side in `DualSVec64<N>` as in one pass of a
/// chunked weight gradient: the first `N` weights seeded, and the states
/// carrying partials in every lane (their sensitivities).
fn bench_rhs_seeded<const N: usize>(
    c: &mut Criterion,
    sim: &modia_runtime::Simulation<VehicleReference, (modia_runtime::ann::Mlp,)>,
    p: &[f64],
) {
    let pd: Vec<DualSVec64<N>> = p
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let j = i.wrapping_sub(VehicleReference::PARAMETERS.len());
            let mut seed = [0.0; N];
            if j < N {
                seed[j] = 1.0;
            }
            DualSVec64::<N>::with_partials(v, &seed)
        })
        .collect();
    let lanes: [f64; N] = std::array::from_fn(|k| 0.01 * (k + 1) as f64);
    let xd = U.map(|u| DualSVec64::<N>::with_partials(u, &lanes));
    let mut dd = [DualSVec64::<N>::constant(0.0); 8];
    c.bench_function(
        &format!("grey-box rhs: network DualSVec64<{N}>, one pass's seeds"),
        |b| {
            b.iter(|| {
                VehicleReference
                    .derivatives(
                        DualSVec64::<N>::constant(1.3),
                        black_box(&xd),
                        black_box(&pd),
                        sim.slots(),
                        &mut dd,
                    )
                    .unwrap()
            })
        },
    );
}

fn bench_gradient(c: &mut Criterion) {
    let maneuver = Maneuver::P1;
    let loss = paper_loss(&maneuver, checkpoints()).expect("reference");
    let mut group = c.benchmark_group("paper loss gradient, 232 weights");
    group.sample_size(10);
    for (theta_name, theta) in [
        ("seeded", paper_network(0).initial_weights()),
        ("fitted", fitted_theta()),
    ] {
        let sim = simulation(&maneuver, &theta).expect("grey box");
        let p = sim.parameters();
        let wrt = Wrt::param_range(sim.slot_weights("fxz").expect("slot"));
        for rtol in [1e-3, 1e-6] {
            let opts =
                gbm_vehicle::experiment::options(&maneuver, rtol, rtol * 1e-3, 0.05).dense(false);
            let primal = solve(
                sim.model(),
                sim.slots(),
                &p,
                &sim.initial_state(),
                0.0,
                10.0,
                &opts.clone().saveat(checkpoints()),
            );
            let prob = sim.problem(0.0, 10.0, &opts).expect("a valid span");
            let gradient = |method| prob.gradient(&loss, &wrt, method);
            let g = gradient(Method::Forward { width: 16 });
            match (&primal, &g) {
                (Ok(t), Ok(g)) => println!(
                    "{theta_name} θ, rtol {rtol:e}: loss {:.4e}, primal {} steps; gradient {} passes, {} steps in all, value spread {:.1e}",
                    g.value,
                    t.stats().accepted_steps,
                    g.passes,
                    g.stats.accepted_steps,
                    g.value_spread
                ),
                _ => println!(
                    "{theta_name} θ, rtol {rtol:e}: primal {:?}, gradient {:?}",
                    primal.as_ref().err(),
                    g.as_ref().err()
                ),
            }
            if g.is_err() {
                continue;
            }
            group.bench_function(format!("{theta_name} θ, rtol {rtol:e}: primal"), |b| {
                b.iter(|| {
                    solve(
                        sim.model(),
                        sim.slots(),
                        black_box(&p),
                        &sim.initial_state(),
                        0.0,
                        10.0,
                        &opts.clone().saveat(checkpoints()),
                    )
                    .unwrap()
                })
            });
            // `Method::Auto` picks the adjoint here; forward mode would
            // pick N = 16 (`chunk_width`). Wider chunks measured worse.
            let case = format!("{theta_name} θ, rtol {rtol:e}");
            for width in [8, 16] {
                group.bench_function(format!("{case}: gradient N={width}"), |b| {
                    b.iter(|| gradient(Method::Forward { width }).unwrap())
                });
            }
            let adjoint = || gradient(Method::Adjoint);
            match adjoint() {
                Ok(a) => println!(
                    "{case}: adjoint {} steps, {} right-hand sides in all; max |adjoint − forward| / max |forward| = {:.1e}",
                    a.stats.accepted_steps,
                    a.stats.derivative_evaluations,
                    g.as_ref().map_or(f64::NAN, |g| a
                        .gradient
                        .iter()
                        .zip(&g.gradient)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0, f64::max)
                        / g.gradient.iter().fold(0.0, |m: f64, y| m.max(y.abs())))
                ),
                Err(e) => println!("{case}: adjoint failed: {e}"),
            }
            group.bench_function(format!("{case}: adjoint"), |b| {
                b.iter(|| adjoint().unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_rhs, bench_gradient);
criterion_main!(benches);
