//! The generic `derivatives` in dual numbers against central finite
//! differences of its own `f64` evaluation: derivatives with respect to the
//! states at every test-vector state (including exact zero slip and a wheel
//! inside the smooth-pole region), and with respect to some parameters.

mod common;

use common::rhs_vectors;
use gbm_vehicle::HandWrittenVehicle;
use gbm_vehicle::hand_written::{N_PARAMETERS, par};
use modia_runtime::num_dual::DualSVec64;
use modia_runtime::{Model, Scalar};

type D8 = DualSVec64<8>;

/// Parameters (and the time) at which `derivatives` sees steering `delta` and
/// the given torques; see `rhs_vectors.rs`.
fn setup(delta: f64, t_f: f64, t_r: f64) -> ([f64; N_PARAMETERS], f64) {
    let mut p = HandWrittenVehicle::default().parameter_vector();
    p[par::DELTA_MAX] = delta;
    p[par::T_F] = t_f;
    p[par::T_R] = t_r;
    (p, if delta == 0.0 { 0.0 } else { 1.5 })
}

fn rhs(t: f64, x: &[f64; 8], p: &[f64]) -> [f64; 8] {
    let mut dx = [0.0; 8];
    HandWrittenVehicle::default()
        .derivatives(t, x, p, &(), &mut dx)
        .unwrap();
    dx
}

/// Step of the central difference for a variable of size `x`, limited to
/// `limit` (to stay inside the smooth pole's parabola for a wheel at rest).
fn step(x: f64, limit: f64) -> f64 {
    (1e-4 * x.abs().max(1e-2)).min(limit)
}

/// Fourth-order central difference `(8 (f(x+h) - f(x-h)) - (f(x+2h) - f(x-2h))) / 12h`
/// of a vector function of one variable.
fn central_difference(f: impl Fn(f64) -> [f64; 8], x: f64, h: f64) -> [f64; 8] {
    let (p1, m1, p2, m2) = (f(x + h), f(x - h), f(x + 2.0 * h), f(x - 2.0 * h));
    std::array::from_fn(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h))
}

/// Compares an analytic Jacobian column against a finite difference one:
/// relative 1e-6, plus an absolute floor of 1e-9 of the row's largest entry
/// (for entries that vanish analytically, where the difference quotient is
/// pure rounding noise).
fn assert_columns_agree(case: &str, var: &str, ad: &[f64; 8], fd: &[f64; 8], row_scale: &[f64; 8]) {
    for i in 0..8 {
        assert!(
            ad[i].is_finite(),
            "{case}: d du[{i}] / d {var} = {} is not finite",
            ad[i]
        );
        let tol = 1e-6 * ad[i].abs() + 1e-9 * row_scale[i] + 1e-300;
        assert!(
            (ad[i] - fd[i]).abs() <= tol,
            "{case}: d du[{i}] / d {var}: dual {:e}, finite difference {:e}",
            ad[i],
            fd[i]
        );
    }
}

#[test]
fn state_jacobian_in_duals_matches_finite_differences() {
    let vehicle = HandWrittenVehicle::default();
    for case in rhs_vectors() {
        let (p, t) = setup(case.delta, case.t_f, case.t_r);
        let xd: [D8; 8] = std::array::from_fn(|j| {
            let mut seed = [0.0; 8];
            seed[j] = 1.0;
            D8::with_partials(case.u[j], &seed)
        });
        let pd = p.map(D8::constant);
        let mut dxd = [D8::constant(0.0); 8];
        vehicle
            .derivatives(D8::constant(t), &xd, &pd, &(), &mut dxd)
            .unwrap();
        let values = rhs(t, &case.u, &p);
        // Values agree to rounding (num-dual divides by multiplying with the reciprocal).
        for i in 0..8 {
            let (a, e) = (dxd[i].value(), values[i]);
            assert!(
                (a - e).abs() <= 1e-14 * e.abs(),
                "{}: dual value of du[{i}] {a:e} vs {e:e}",
                case.name
            );
        }

        let jac: [[f64; 8]; 8] =
            std::array::from_fn(|j| std::array::from_fn(|i| dxd[i].partial(j)));
        let mut row_scale = [0.0f64; 8];
        for col in &jac {
            for i in 0..8 {
                row_scale[i] = row_scale[i].max(col[i].abs());
            }
        }
        for (j, name) in HandWrittenVehicle::STATES.iter().enumerate() {
            // Wheel speeds inside the pole region: stay well inside it.
            let limit = if j >= 6 { 1e-6 } else { f64::INFINITY };
            let h = step(case.u[j], limit);
            let fd = central_difference(
                |xj| {
                    let mut x = case.u;
                    x[j] = xj;
                    rhs(t, &x, &p)
                },
                case.u[j],
                h,
            );
            assert_columns_agree(&case.name, name, &jac[j], &fd, &row_scale);
        }
    }
}

#[test]
fn parameter_sensitivities_in_duals_match_finite_differences() {
    // Inside pulse 1 of p1 at a generic state, so that the steering
    // parameters matter; also the tyre shape factor and the mass.
    let vehicle = HandWrittenVehicle::default();
    let case = rhs_vectors()
        .into_iter()
        .find(|c| c.name == "generic_1")
        .unwrap();
    let p = vehicle.parameter_vector();
    let t = 1.3;
    let seeded = [
        par::DELTA_MAX,
        par::T_TURN,
        par::C,
        par::M,
        par::L_F,
        par::T_F,
        par::I_WF,
        par::W,
    ];
    let pd: [D8; N_PARAMETERS] =
        std::array::from_fn(|k| match seeded.iter().position(|&s| s == k) {
            Some(j) => {
                let mut seed = [0.0; 8];
                seed[j] = 1.0;
                D8::with_partials(p[k], &seed)
            }
            None => D8::constant(p[k]),
        });
    let xd = case.u.map(D8::constant);
    let mut dxd = [D8::constant(0.0); 8];
    vehicle
        .derivatives(D8::constant(t), &xd, &pd, &(), &mut dxd)
        .unwrap();

    let cols: Vec<[f64; 8]> = (0..seeded.len())
        .map(|j| std::array::from_fn(|i| dxd[i].partial(j)))
        .collect();
    let mut row_scale = [0.0f64; 8];
    for col in &cols {
        for i in 0..8 {
            row_scale[i] = row_scale[i].max(col[i].abs());
        }
    }
    for (j, &k) in seeded.iter().enumerate() {
        let h = step(p[k], f64::INFINITY);
        let fd = central_difference(
            |pk| {
                let mut q = p;
                q[k] = pk;
                rhs(t, &case.u, &q)
            },
            p[k],
            h,
        );
        assert_columns_agree(
            "generic_1 at t = 1.3",
            HandWrittenVehicle::PARAMETERS[k],
            &cols[j],
            &fd,
            &row_scale,
        );
    }
}

#[test]
fn time_derivative_in_duals_follows_the_steering_rate() {
    // d(du)/dt only comes from delta(t); compare with finite differences in t.
    let vehicle = HandWrittenVehicle::default();
    let p = vehicle.parameter_vector();
    let x = rhs_vectors()
        .into_iter()
        .find(|c| c.name == "generic_2")
        .unwrap()
        .u;
    for t in [1.2, 3.7, 6.4, 8.9] {
        let td = DualSVec64::<1>::with_partials(t, &[1.0]);
        let mut dxd = [DualSVec64::<1>::constant(0.0); 8];
        vehicle
            .derivatives(
                td,
                &x.map(DualSVec64::<1>::constant),
                &p.map(DualSVec64::<1>::constant),
                &(),
                &mut dxd,
            )
            .unwrap();
        let fd = central_difference(|tt| rhs(tt, &x, &p), t, 1e-4);
        let ad: [f64; 8] = std::array::from_fn(|i| dxd[i].partial(0));
        let scale = ad.map(f64::abs);
        assert_columns_agree(&format!("t = {t}"), "time", &ad, &fd, &scale);
    }
}
