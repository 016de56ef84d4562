//! The generated reverse-mode code (`Model::derivatives_vjp`) against
//! vector–Jacobian products computed independently in forward mode: every
//! model here, at several random points `(x, p, v̄)`, to 1e-12 relative.

use modia_runtime::ann::{Activation, Mlp, Residual};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Model, Scalar, Slot, Slots, model};

/// `a · tanh(b) + b²`, a user function for the macro to treat as opaque.
pub fn blend<T: Scalar>(a: T, b: T) -> T {
    a * b.tanh() + b * b
}

model! {
    /// Every built-in function of the language, and `if` on states and on time.
    pub model Builtins {
        param k = 0.7, q = 1.3, n = 2.5;
        var x(init = 0.4), y(init = 0.9), z(init = 1.2), u, w, s;
        equations {
            u = sin(x) * cos(y) + tan(0.3 * x) + asin(0.5 * x) + acos(0.4 * y) + atan(z);
            w = atan2(y, x) + sinh(0.2 * z) + cosh(0.3 * x) + tanh(k * y) + exp(-z) + ln(z + 1);
            s = sqrt(z + 2) + abs(x - y) + sign(x) + min(x, y) + max(y, z * q) + pow(z, n) + pow(z, 1.5) + powi(y, 3);
            der(x) = u - k * x + if time < 0.5 { q * y } else { -x / (1 + z * z) };
            der(y) = w / (2 + y * y) + if x > y { blend(x, z) } else { sqrt(y) };
            der(z) = -s * 0.1 + blend(k, y) * z;
        }
    }

    /// A sine source, a resistor, a diode and a capacitor: a torn nonlinear loop.
    pub model Diode {
        param A = 5, w = 6.283185307179586, R = 100, C = 0.001, Is = 1e-12, Vt = 0.025;
        var vS, vR, vD(start = 0.6), i, vC(init = 0);
        equations {
            vS = A * sin(w * time);
            vS = vR + vD + vC;
            vR = R * i;
            #[name(diode_law)]
            i = Is * (exp(vD / Vt) - 1);
            C * der(vC) = i;
        }
    }

    /// The diode's law as a slot inside the loop.
    pub model DiodeSlot {
        extends Diode;
        #[replace_with_ann(diode, inputs = [vD])]
        tag diode_law;
    }

    /// A slot outside loops whose physics reads another of its outputs.
    pub model Loads {
        param m = 2, g = 9.81, h = 0.4;
        var x(init = 0.3), v(init = 1), a, f1, f2;
        equations {
            #[replace_with_ann(loads, inputs = [x, v, h])]
            a = h * sin(x) + 1;
            #[replace_with_ann(loads)]
            f1 = m * g * a / (a + v * v);
            #[replace_with_ann(loads)]
            f2 = m * g - f1 * f1 / 10;
            der(x) = v;
            der(v) = (f1 - f2) / m - 0.1 * v;
        }
    }
}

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
        let pd: Vec<D> = p
            .iter()
            .enumerate()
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

/// The generated VJP equals the dual-number one at `points` random points
/// around `x0`, `p0` (each entry moved by up to `spread` relative), for
/// times in `[0, 1)`, the adjoints added to what they held.
fn check<M: Model, S: Slots>(m: &M, slots: &S, x0: &[f64], p0: &[f64], spread: f64, seed: u64) {
    // The generated reverse sweep, not the forward-mode default.
    assert!(M::SOURCE.contains("fn derivatives_vjp"), "{}", M::NAME);
    let mut rng = Lcg(seed);
    for point in 0..4 {
        let mv = |v: f64, r: &mut Lcg| v * (1.0 + spread * r.next()) + spread * 0.1 * r.next();
        let x: Vec<f64> = x0.iter().map(|&v| mv(v, &mut rng)).collect();
        let p: Vec<f64> = p0
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                if i < M::PARAMETERS.len() {
                    mv(v, &mut rng)
                } else {
                    v
                }
            })
            .collect();
        let v: Vec<f64> = x.iter().map(|_| rng.next()).collect();
        let t = 0.5 * (rng.next() + 1.0);
        let expected = dual_vjp(m, t, &x, &p, slots, &v);
        let (mut xb, mut pb) = (vec![0.25; x.len()], vec![-0.5; p.len()]);
        m.derivatives_vjp(t, &x, &p, slots, &v, &mut xb, &mut pb)
            .unwrap();
        let got: Vec<f64> = xb
            .iter()
            .map(|g| g - 0.25)
            .chain(pb.iter().map(|g| g + 0.5))
            .collect();
        let scale = expected.iter().fold(1e-300f64, |a, e| a.max(e.abs()));
        for (j, (g, e)) in got.iter().zip(&expected).enumerate() {
            assert!(
                (g - e).abs() <= 1e-12 * scale.max(1.0) || (g - e).abs() <= 1e-12 * e.abs(),
                "{}: point {point}, entry {j}: generated {g}, duals {e}",
                M::NAME
            );
        }
    }
}

/// The resolved parameters and initial state of `m` with slot weights `w`.
fn start<M: Model>(m: &M, weights: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut p = vec![0.0; M::PARAMETERS.len()];
    m.resolve_parameters(&vec![None; p.len()], &mut p);
    let mut x0 = vec![0.0; M::STATES.len()];
    m.initial_state(&p, &mut x0);
    p.extend_from_slice(weights);
    (x0, p)
}

fn net(inputs: usize, outputs: usize, seed: u64) -> (Mlp, Vec<f64>) {
    let mlp = Mlp::new(
        &[inputs, 5, outputs],
        &[Activation::Tanh, Activation::Identity],
    )
    .unwrap();
    let mut rng = Lcg(seed);
    let w = (0..mlp.n_weights()).map(|_| 0.5 * rng.next()).collect();
    (mlp, w)
}

#[test]
fn builtins_ifs_and_user_functions_match_dual_numbers() {
    let (x0, p) = start(&Builtins, &[]);
    check(&Builtins, &(), &x0, &p, 0.3, 1);
}

#[test]
fn a_torn_nonlinear_loop_matches_dual_numbers() {
    let (x0, p) = start(&Diode, &[]);
    check(&Diode, &(), &[0.2 + x0[0]], &p, 0.2, 2);
}

#[test]
fn a_loop_with_a_weighted_slot_matches_dual_numbers() {
    let (mlp, w) = net(1, 1, 3);
    let (x0, p) = start(&DiodeSlot, &w);
    check(&DiodeSlot, &(mlp,), &[0.2 + x0[0]], &p, 0.2, 3);
}

#[test]
fn slots_by_network_physics_and_residual_match_dual_numbers() {
    let (x0, p) = start(&Loads, &[]);
    check(&Loads, &(), &x0, &p, 0.3, 4);
    let (mlp, w) = net(3, 2, 5);
    let (x0, p) = start(&Loads, &w);
    check(&Loads, &(mlp.clone(),), &x0, &p, 0.3, 6);
    check(&Loads, &(Residual(mlp),), &x0, &p, 0.3, 7);
}
