//! Cost of one right-hand side of the vehicle: the hand-written `f64`
//! reference (the baseline for generated code), and the generic hand-written
//! model in `f64` and in dual numbers, at the `generic_1` state of the spec's
//! test vectors.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::hand_written::vehicle_signals;
use gbm_vehicle::{HandWrittenVehicle, VehicleParams, reference_rhs};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Model, Scalar};
use std::hint::black_box;

/// The `generic_1` entry of `data/vehicle-rhs-vectors.json`.
const U: [f64; 8] = [28.0, 3.0, 0.2, 0.3, 50.0, 2.0, 95.0, 92.0];
const DELTA: f64 = 0.1;
const T_F: f64 = 1000.0;
const T_R: f64 = 0.0;

fn bench_rhs(c: &mut Criterion) {
    let params = VehicleParams::default();
    c.bench_function("reference_rhs f64 (generic_1)", |b| {
        b.iter(|| {
            reference_rhs(
                black_box(&params),
                black_box(&U),
                black_box(DELTA),
                black_box(T_F),
                black_box(T_R),
            )
        })
    });

    let vehicle = HandWrittenVehicle::default();
    let p = vehicle.parameter_vector();
    c.bench_function("hand-written model signals f64 (generic_1)", |b| {
        b.iter(|| {
            vehicle_signals(
                black_box(&p),
                black_box(&U),
                black_box(DELTA),
                T_F,
                T_R,
                &(),
            )
            .du
        })
    });
    c.bench_function("hand-written Model::derivatives f64 (t = 1.3)", |b| {
        let mut dx = [0.0; 8];
        b.iter(|| {
            vehicle
                .derivatives(black_box(1.3), black_box(&U), black_box(&p), &(), &mut dx)
                .unwrap();
            dx
        })
    });

    type D8 = DualSVec64<8>;
    let xd: [D8; 8] = std::array::from_fn(|j| {
        let mut seed = [0.0; 8];
        seed[j] = 1.0;
        D8::with_partials(U[j], &seed)
    });
    let pd = p.map(D8::constant);
    c.bench_function(
        "hand-written Model::derivatives DualSVec64<8> on states (t = 1.3)",
        |b| {
            let mut dx = [D8::constant(0.0); 8];
            b.iter(|| {
                vehicle
                    .derivatives(
                        black_box(D8::constant(1.3)),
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
