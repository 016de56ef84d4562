//! Cost of one right-hand side of the vehicle at the `generic_1` state of the
//! spec's test vectors: the generated `VehicleReference::derivatives` in
//! `f64` against the hand-written `f64` reference (both evaluate the same
//! steering function of time), the generated reverse sweep
//! (`derivatives_vjp`), and the generated code in 8-wide duals.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::{Maneuver, VehicleParams, VehicleReference, reference_rhs, steering};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Model, Scalar};
use std::hint::black_box;

/// The `generic_1` state of `data/vehicle-rhs-vectors.json`.
const U: [f64; 8] = [28.0, 3.0, 0.2, 0.3, 50.0, 2.0, 95.0, 92.0];
/// A time inside the first steering pulse of p1.
const T: f64 = 1.3;

fn bench_rhs(c: &mut Criterion) {
    let params = VehicleParams::default();
    let m = Maneuver::P1;
    c.bench_function("vehicle rhs: hand-written f64", |b| {
        b.iter(|| {
            let t = black_box(T);
            let delta = steering(t, m.delta_max, m.turn_time, m.switch_time, m.oncoming_time);
            reference_rhs(
                black_box(&params),
                black_box(&U),
                delta,
                m.torque_front,
                0.0,
            )
        })
    });

    let mut p = vec![0.0; VehicleReference::PARAMETERS.len()];
    VehicleReference.resolve_parameters(&vec![None; p.len()], &mut p);
    c.bench_function("vehicle rhs: generated f64", |b| {
        let mut dx = [0.0; 8];
        b.iter(|| {
            VehicleReference
                .derivatives(black_box(T), black_box(&U), black_box(&p), &(), &mut dx)
                .unwrap();
            dx
        })
    });

    // The generated reverse sweep beside the f64 right-hand side above:
    // (∂f/∂x)ᵀ·v̄ and (∂f/∂p)ᵀ·v̄ in one call.
    c.bench_function("vehicle rhs: generated derivatives_vjp", |b| {
        let v_bar = [1.0, -0.5, 0.25, 2.0, 0.1, -0.3, 0.7, 0.05];
        let (mut x_bar, mut p_bar) = ([0.0; 8], vec![0.0; p.len()]);
        b.iter(|| {
            VehicleReference
                .derivatives_vjp(
                    black_box(T),
                    black_box(&U),
                    black_box(&p),
                    &(),
                    black_box(&v_bar),
                    &mut x_bar,
                    &mut p_bar,
                )
                .unwrap();
            x_bar[0]
        })
    });

    type D8 = DualSVec64<8>;
    let xd: [D8; 8] = std::array::from_fn(|j| {
        let mut seed = [0.0; 8];
        seed[j] = 1.0;
        D8::with_partials(U[j], &seed)
    });
    let pd: Vec<D8> = p.iter().map(|&v| D8::constant(v)).collect();
    c.bench_function(
        "vehicle rhs: generated DualSVec64<8> seeded on states",
        |b| {
            let mut dx = [D8::constant(0.0); 8];
            b.iter(|| {
                VehicleReference
                    .derivatives(
                        black_box(D8::constant(T)),
                        black_box(&xd),
                        black_box(&pd),
                        &(),
                        &mut dx,
                    )
                    .unwrap();
                dx
            })
        },
    );
}

criterion_group!(benches, bench_rhs);
criterion_main!(benches);
