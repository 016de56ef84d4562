//! The grey-box vehicle: the cost of the network in the right-hand side
//! (the library's slot against a hand-written grey box: hand-written
//! physics and a hand-written network with the same weights), of the
//! network alone and of its backpropagation, the primal solve of both grey
//! boxes, and the gradient of the paper's loss (32 checkpoints, x and y, [0, 10] s)
//! with respect to all 232 weights by chunked forward mode and by the
//! discrete adjoint, at the paper's tolerances (rtol 1e-3, atol 1e-6) and
//! at rtol 1e-6, at the seeded initial weights and at the fitted ones.

use criterion::{Criterion, criterion_group, criterion_main};
use gbm_vehicle::grey_box::{
    PaperNetwork, checkpoints, fitted_theta, paper_loss, paper_network, simulation,
};
use gbm_vehicle::{HandWrittenVehicle, Maneuver, VehicleReference};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{
    ErrorNorm, Method, Model, Scalar, Slot, SlotShape, Slots, Weights, Wrt, solve,
};
use std::hint::black_box;

const U: [f64; 8] = [28.0, 3.0, 0.2, 0.3, 50.0, 2.0, 95.0, 92.0];

type Grey = modia_runtime::Simulation<VehicleReference, (PaperNetwork,)>;

/// The paper's 9-10-10-2 ReLU network written by hand: the weights in
/// arrays, one straight loop per layer.
struct HandNetwork {
    w1: [[f64; 9]; 10],
    b1: [f64; 10],
    w2: [[f64; 10]; 10],
    b2: [f64; 10],
    w3: [[f64; 10]; 2],
    b3: [f64; 2],
}

impl HandNetwork {
    /// The network with the weights `theta`, in the layout of [`paper_network`].
    fn new(theta: &[f64]) -> HandNetwork {
        let mut it = theta.iter().copied();
        let mut next = || it.next().expect("232 weights");
        let w1 = std::array::from_fn(|_| std::array::from_fn(|_| next()));
        let b1 = std::array::from_fn(|_| next());
        let w2 = std::array::from_fn(|_| std::array::from_fn(|_| next()));
        let b2 = std::array::from_fn(|_| next());
        let w3 = std::array::from_fn(|_| std::array::from_fn(|_| next()));
        let b3 = std::array::from_fn(|_| next());
        HandNetwork {
            w1,
            b1,
            w2,
            b2,
            w3,
            b3,
        }
    }

    #[inline]
    fn eval<T: Scalar>(&self, v: &[T; 9]) -> [T; 2] {
        let h1 = layer(&self.w1, &self.b1, v, true);
        let h2 = layer(&self.w2, &self.b2, &h1, true);
        layer(&self.w3, &self.b3, &h2, false)
    }
}

/// `max(W x + b, 0)` (`relu`) or `W x + b`.
#[inline(always)]
fn layer<T: Scalar, const I: usize, const O: usize>(
    w: &[[f64; I]; O],
    b: &[f64; O],
    x: &[T; I],
    relu: bool,
) -> [T; O] {
    std::array::from_fn(|o| {
        let z = w[o]
            .iter()
            .zip(x)
            .fold(T::from(b[o]), |z, (&w, &x)| z + T::from(w) * x);
        if relu && z.value() <= 0.0 {
            T::from(0.0)
        } else {
            z
        }
    })
}

/// The hand-written network as the one slot of [`HandWrittenVehicle`]: the
/// hand-written grey box (its weights are in the network, not in `p`).
impl Slots for HandNetwork {
    fn len(&self) -> Option<usize> {
        Some(1)
    }
    fn shape(&self, _slot: usize) -> Option<SlotShape> {
        Some(SlotShape {
            inputs: 9,
            outputs: 2,
            weights: 0,
            fixed: 0,
        })
    }
    #[inline]
    fn needs_physics(&self, _slot: usize) -> bool {
        false
    }
    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(
        &self,
        _slot: usize,
        inputs: &[T],
        _weights: W,
        outputs: &mut [T],
    ) {
        let v: &[T; 9] = inputs.try_into().expect("9 inputs");
        outputs.copy_from_slice(&self.eval(v));
    }
    fn weight_count(&self) -> usize {
        0
    }
    fn weight_names(&self, _slot_names: &[&str]) -> Vec<String> {
        Vec::new()
    }
    fn initial_weights(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// The network inputs of the grey box at `U` (from the reference's observation).
fn network_inputs(p: &[f64]) -> [f64; 9] {
    let mut out = vec![0.0; VehicleReference::VARIABLES.len()];
    VehicleReference
        .observe(
            1.3,
            &U,
            &p[..VehicleReference::PARAMETERS.len()],
            &(),
            &mut out,
        )
        .expect("observable");
    let var = |n: &str| {
        out[VehicleReference::VARIABLES
            .iter()
            .position(|v| *v == n)
            .unwrap()]
    };
    let par = |n: &str| {
        p[VehicleReference::PARAMETERS
            .iter()
            .position(|v| *v == n)
            .unwrap()]
    };
    [
        par("h"),
        var("mu_Fx"),
        var("delta"),
        var("mu_Fy"),
        par("l_F"),
        par("m"),
        par("g"),
        var("mu_Rx"),
        par("l_R"),
    ]
}

fn bench_network(c: &mut Criterion) {
    let theta = fitted_theta();
    let sim = simulation(VehicleReference, &Maneuver::P1, &theta).expect("grey box");
    let v = network_inputs(&sim.parameters());
    let (net, fixed, hand) = (paper_network(0), &sim.slots().0, HandNetwork::new(&theta));
    let mut y = [0.0; 2];
    let mut y_fixed = [0.0; 2];
    net.eval(&v, &theta, &mut y);
    fixed.eval(&v, &theta, &mut y_fixed);
    assert_eq!(y, hand.eval(&v), "Mlp and the hand-written network agree");
    assert_eq!(y, y_fixed, "Mlp and FixedMlp agree");
    c.bench_function("9-10-10-2 network f64: hand-written", |b| {
        b.iter(|| hand.eval(black_box(&v)))
    });
    c.bench_function("9-10-10-2 network f64: FixedMlp::eval", |b| {
        b.iter(|| fixed.eval(black_box(&v), black_box(&theta), &mut y))
    });
    c.bench_function("9-10-10-2 network f64: Mlp::eval", |b| {
        b.iter(|| net.eval(black_box(&v), black_box(&theta), &mut y))
    });
    let (mut v_bar, mut theta_bar) = ([0.0; 9], vec![0.0; theta.len()]);
    c.bench_function("9-10-10-2 network f64: FixedMlp::vjp", |b| {
        b.iter(|| {
            fixed.vjp(
                black_box(&v),
                black_box(&theta),
                black_box(&[0.7, -1.1]),
                &mut v_bar,
                &mut theta_bar,
            )
        })
    });
    c.bench_function("9-10-10-2 network f64: Mlp::vjp", |b| {
        b.iter(|| {
            net.vjp(
                black_box(&v),
                black_box(&theta),
                black_box(&[0.7, -1.1]),
                &mut v_bar,
                &mut theta_bar,
            )
        })
    });
}

fn bench_rhs(c: &mut Criterion) {
    let sim = simulation(VehicleReference, &Maneuver::P1, &fitted_theta()).expect("grey box");
    let p = sim.parameters();
    let hand = HandNetwork::new(&fitted_theta());
    let hand_p = HandWrittenVehicle::on(Maneuver::P1).parameter_vector();
    let (mut dx, mut dx_hand) = ([0.0; 8], [0.0; 8]);
    VehicleReference
        .derivatives(1.3, &U, &p, sim.slots(), &mut dx)
        .unwrap();
    HandWrittenVehicle::on(Maneuver::P1)
        .derivatives(1.3, &U, &hand_p, &hand, &mut dx_hand)
        .unwrap();
    for (a, b) in dx.iter().zip(&dx_hand) {
        assert!(
            (a - b).abs() <= 1e-12 * b.abs(),
            "the grey boxes differ: {dx:?} against {dx_hand:?}"
        );
    }
    c.bench_function("grey-box rhs f64: hand-written physics and network", |b| {
        b.iter(|| {
            HandWrittenVehicle::on(Maneuver::P1)
                .derivatives(
                    black_box(1.3),
                    black_box(&U),
                    black_box(&hand_p),
                    &hand,
                    &mut dx_hand,
                )
                .unwrap()
        })
    });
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
    c.bench_function("grey-box rhs f64: generated physics, 9-10-10-2 slot", |b| {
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
fn bench_rhs_seeded<const N: usize>(c: &mut Criterion, sim: &Grey, p: &[f64]) {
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

/// The grey box's primal solve over [0, 10] s.
fn grey_solve(
    sim: &Grey,
    p: &[f64],
    opts: &modia_runtime::Options,
) -> Result<modia_runtime::Trajectory<f64>, modia_runtime::SimError> {
    solve(
        sim.model(),
        sim.slots(),
        black_box(p),
        &sim.initial_state(0.0)?,
        0.0,
        10.0,
        opts,
    )
}

/// The primal solve of the paper's loss (rtol 1e-3, [0, 10] s, states at
/// the checkpoints): the generated grey box with the library's slot against
/// the hand-written grey box.
fn bench_solve(c: &mut Criterion) {
    let maneuver = Maneuver::P1;
    let theta = fitted_theta();
    let sim = simulation(VehicleReference, &maneuver, &theta).expect("grey box");
    let p = sim.parameters();
    let hand = HandNetwork::new(&theta);
    let hand_model = HandWrittenVehicle::on(maneuver);
    let hand_p = hand_model.parameter_vector();
    let hand_x0 = gbm_vehicle::VehicleParams::SPEC.initial_state();
    let opts = gbm_vehicle::experiment::options(&maneuver, 1e-3, 1e-6, 0.05)
        .dense(false)
        .saveat(checkpoints());
    let grey = || grey_solve(&sim, &p, &opts);
    let by_hand = || {
        solve(
            &hand_model,
            &hand,
            black_box(&hand_p),
            &hand_x0,
            0.0,
            10.0,
            &opts,
        )
    };
    let (a, b) = (
        grey().expect("grey box solves"),
        by_hand().expect("hand-written solves"),
    );
    // The same work: the same steps and right-hand sides. The two grey
    // boxes differ by round-off in the rhs, which the vehicle amplifies
    // over the run (1e-15 at the start, 1e-2 at 10 s), so the states are
    // compared over the first second.
    assert_eq!(a.stats(), b.stats(), "the same steps");
    for k in 0..4 {
        for (x, y) in a.saved(k).iter().zip(b.saved(k)) {
            assert!(
                (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
                "at checkpoint {k}: {:?} against {:?}",
                a.saved(k),
                b.saved(k)
            );
        }
    }
    c.bench_function("grey-box primal solve, rtol 1e-3: hand-written", |bch| {
        bch.iter(|| by_hand().unwrap())
    });
    c.bench_function(
        "grey-box primal solve, rtol 1e-3: generated with the slot",
        |bch| bch.iter(|| grey().unwrap()),
    );
}

/// `max |a − b| / max |b|`: how far gradient `a` is from the reference `b`.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let diff = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    diff / b.iter().fold(0.0, |m: f64, y| m.max(y.abs()))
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
        let sim = simulation(VehicleReference, &maneuver, &theta).expect("grey box");
        let p = sim.parameters();
        let wrt = Wrt::param_range(sim.slot_weights("fxz").expect("slot"));
        for rtol in [1e-3, 1e-6] {
            let opts =
                gbm_vehicle::experiment::options(&maneuver, rtol, rtol * 1e-3, 0.05).dense(false);
            let primal = solve(
                sim.model(),
                sim.slots(),
                &p,
                &sim.initial_state(0.0).expect("the vehicle starts"),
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
                let opts = opts.clone().saveat(checkpoints());
                b.iter(|| grey_solve(&sim, &p, &opts).unwrap())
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
                    g.as_ref()
                        .map_or(f64::NAN, |g| relative_difference(&a.gradient, &g.gradient))
                ),
                Err(e) => println!("{case}: adjoint failed: {e}"),
            }
            group.bench_function(format!("{case}: adjoint"), |b| {
                b.iter(|| adjoint().unwrap())
            });
            // The adjoint on the steps of the values alone (its taped solve
            // is the primal's), against forward mode on steps that control
            // the sensitivities too.
            let values_only = sim
                .problem(0.0, 10.0, &opts.clone().error_norm(ErrorNorm::ValuesOnly))
                .expect("a valid span");
            let on_values = || values_only.gradient(&loss, &wrt, Method::Adjoint);
            match on_values() {
                Ok(a) => println!(
                    "{case}: values-only adjoint {} steps; max |adjoint − forward| / max |forward| = {:.1e}",
                    a.stats.accepted_steps,
                    g.as_ref()
                        .map_or(f64::NAN, |g| relative_difference(&a.gradient, &g.gradient))
                ),
                Err(e) => println!("{case}: values-only adjoint failed: {e}"),
            }
            group.bench_function(format!("{case}: adjoint on values-only steps"), |b| {
                b.iter(|| on_values().unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(
    benches,
    bench_network,
    bench_rhs,
    bench_solve,
    bench_gradient
);
criterion_main!(benches);
