//! The check that a model's `derivatives_vjp` is the transposed Jacobian of
//! its `derivatives`: against vector–Jacobian products computed
//! independently in forward mode (`DualSVec64` seeded over every state and
//! parameter), at random points, to 1e-12.
//!
//! Shared by the integration tests of the `tests` crate, gbm-vehicle's and
//! the runtime's own models (`#[path]`-included, so it names the runtime as
//! `modia_runtime` only: the runtime names itself so too).

use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Model, Scalar, Slots};

/// A deterministic generator of points in `[-1, 1)`.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// `v` moved by up to 20 %, a zero by up to 0.1.
    fn around(&mut self, v: f64) -> f64 {
        if v == 0.0 {
            0.1 * self.next()
        } else {
            v * (1.0 + 0.2 * self.next())
        }
    }
}

/// `v̄ᵀ·∂f/∂(x, p)` by forward mode: `DualSVec64<4>` seeded over every
/// state and parameter, four at a time.
fn dual_vjp<M: Model, S: Slots>(
    m: &M,
    t: f64,
    x: &[f64],
    p: &[f64],
    slots: &S,
    v: &[f64],
) -> Vec<f64> {
    type D = DualSVec64<4>;
    let n = x.len() + p.len();
    let mut out = vec![0.0; n];
    for start in (0..n).step_by(4) {
        let seed = |j: usize, value: f64| {
            let mut e = [0.0; 4];
            if (start..start + 4).contains(&j) {
                e[j - start] = 1.0;
            }
            D::with_partials(value, &e)
        };
        let xd: Vec<D> = x.iter().enumerate().map(|(j, &v)| seed(j, v)).collect();
        let pd: Vec<D> = (p.iter().enumerate())
            .map(|(j, &v)| seed(x.len() + j, v))
            .collect();
        let mut dx = vec![D::from(0.0); x.len()];
        m.derivatives(D::from(t), &xd, &pd, slots, &mut dx).unwrap();
        for (lane, o) in out[start..n.min(start + 4)].iter_mut().enumerate() {
            *o = dx.iter().zip(v).map(|(d, w)| d.partial(lane) * w).sum();
        }
    }
    out
}

/// Asserts that `m.derivatives_vjp` with `slots` equals the dual-number
/// vector–Jacobian product to 1e-12 relative to its largest entry (at
/// least 1, the size of what the adjoints held before) at four random
/// points for times in `[0, 1)`: states,
/// physical parameters and slot weights each moved around the model's
/// defaults (its initial state, resolved parameters, the slots' initial
/// weights), `v̄` in `[-1, 1)`, the adjoints added to what they held.
///
/// A point where `derivatives` itself is not finite (outside the domain of
/// a `sqrt`, past a model's blow-up) is drawn again. `m` must have the
/// macro's reverse sweep, not the forward-mode default.
pub fn check<M: Model, S: Slots>(m: &M, slots: &S, seed: u64) {
    check_around(m, slots, &slots.initial_weights(), seed);
}

/// [`check`] with the slot weights drawn around `weights` (trained ones,
/// say) instead of the slots' initial weights.
pub fn check_around<M: Model, S: Slots>(m: &M, slots: &S, weights: &[f64], seed: u64) {
    // The generated reverse sweep, not the forward-mode default.
    assert!(M::SOURCE.contains("fn derivatives_vjp"), "{}", M::NAME);
    let mut p0 = vec![0.0; M::PARAMETERS.len()];
    m.resolve_parameters(&vec![None; p0.len()], &mut p0);
    let mut x0 = vec![0.0; M::STATES.len()];
    m.initial_state(&p0, &mut x0);
    assert_eq!(weights.len(), slots.weight_count(), "{}: weights", M::NAME);
    p0.extend(weights);
    let mut rng = Lcg(seed);
    let (mut checked, mut drawn) = (0, 0);
    while checked < 4 {
        drawn += 1;
        assert!(
            drawn <= 100,
            "{}: no point with finite derivatives",
            M::NAME
        );
        let x: Vec<f64> = x0.iter().map(|&v| rng.around(v)).collect();
        let p: Vec<f64> = p0.iter().map(|&v| rng.around(v)).collect();
        let v: Vec<f64> = x.iter().map(|_| rng.next()).collect();
        let t = 0.5 * (rng.next() + 1.0);
        let mut dx = vec![0.0; x.len()];
        match m.derivatives(t, &x, &p, slots, &mut dx) {
            Ok(()) if dx.iter().all(|d| d.is_finite()) => {}
            _ => continue,
        }
        let expected = dual_vjp(m, t, &x, &p, slots, &v);
        let (mut xb, mut pb) = (vec![0.25; x.len()], vec![-0.5; p.len()]);
        m.derivatives_vjp(t, &x, &p, slots, &v, &mut xb, &mut pb)
            .unwrap();
        let got = (xb.iter().map(|g| g - 0.25)).chain(pb.iter().map(|g| g + 0.5));
        let scale = expected.iter().fold(1.0f64, |a, e| a.max(e.abs()));
        for (j, (g, e)) in got.zip(&expected).enumerate() {
            let entry = match j.checked_sub(x.len()) {
                None => format!("state {}", M::STATES[j]),
                Some(i) => match M::PARAMETERS.get(i) {
                    Some(name) => format!("parameter {name}"),
                    None => format!("weight {}", i - M::PARAMETERS.len()),
                },
            };
            assert!(
                (g - e).abs() <= 1e-12 * scale,
                "{}: {entry}: generated {g}, duals {e} (largest {scale}) at t = {t}, x = {x:?}, p = {p:?}, v̄ = {v:?}",
                M::NAME
            );
        }
        checked += 1;
    }
}
