//! Elementary functions of the vehicle model (spec `vehicle-model.md` §3, §4.3-§4.5).
//!
//! Every function is generic over the runtime's [`Scalar`], so the same code
//! runs in `f64` (values) and in dual numbers (derivatives). All arguments are
//! of the scalar type, so the functions can be called from a `model!` block as
//! user functions of the form `fn f<T: Scalar>(a: T, ...) -> T`, with the
//! tyre constants as (differentiable) parameters.
//!
//! Piecewise definitions branch on the real part ([`Scalar::value`]) of their
//! argument, as the solvers do: the dual parts then carry the derivative of
//! the branch that is active at that point.

use modia_runtime::Scalar;

/// Half-width `x_i` of the [`smooth_pole`] region, in rad/s (spec §3.1, assumption A1).
pub const SMOOTH_POLE_HALF_WIDTH: f64 = 1e-3;

/// Combined slip below which [`friction_gain`] uses its Taylor expansion (spec §3.3).
pub const FRICTION_GAIN_TAYLOR_BELOW: f64 = 1e-6;

/// `1/|x|` with the pole removed: a parabola for `|x| <= x_i` (spec §3.1, paper Eq. 3).
///
/// ```text
/// smooth_pole(x) = 1/|x|                               if |x| >  x_i
///                = -(1/2) x^2 / x_i^3 + (3/2) / x_i    if |x| <= x_i,   x_i = 1e-3
/// ```
///
/// The slips of §4.3 divide by the wheel spin rate; this keeps them finite for
/// a locked wheel. The function is even and C¹ (value `1/x_i` and slope
/// `∓1/x_i²` at `±x_i`), with its maximum `1.5/x_i = 1500` at 0.
#[inline]
pub fn smooth_pole<T: Scalar>(x: T) -> T {
    const XI: f64 = SMOOTH_POLE_HALF_WIDTH;
    let v = x.value();
    if v > XI {
        x.recip()
    } else if v < -XI {
        -x.recip()
    } else {
        x * x * (-0.5 / (XI * XI * XI)) + 1.5 / XI
    }
}

/// Pacejka's magic formula `MF(s) = D sin(C atan(B s))` (spec §3.2).
///
/// The friction coefficient as a function of the combined slip `s >= 0`;
/// `b`, `c`, `d` are the stiffness, shape and peak factors.
#[inline]
pub fn magic_formula<T: Scalar>(s: T, b: T, c: T, d: T) -> T {
    (c * (b * s).atan()).sin() * d
}

/// `G(s) = MF(s)/s`, continued to `G(0) = B C D` (spec §3.3).
///
/// The friction coefficient along one slip direction is `-s_ij G(s_i)`, which
/// is `-(s_ij/s_i) MF(s_i)` without the 0/0 at zero slip (the initial state of
/// every maneuver has no slip at all). Below `|s| < 1e-6` the Taylor form
/// `B C D (1 - (B s)^2 (1/3 + C^2/6))` is used; its error there is of order
/// `(B s)^4`, far below rounding. The result is never NaN for finite
/// arguments, and its dual parts are finite at `s = 0` (`G'(0) = 0`).
/// `G` is even in `s`, so a negative argument is accepted.
#[inline]
pub fn friction_gain<T: Scalar>(s: T, b: T, c: T, d: T) -> T {
    if s.value().abs() < FRICTION_GAIN_TAYLOR_BELOW {
        let bs = b * s;
        b * c * d * (-(bs * bs) * (c * c * (1.0 / 6.0) + 1.0 / 3.0) + 1.0)
    } else {
        magic_formula(s, b, c, d) / s
    }
}

/// Friction coefficient along one slip direction, `mu_ij = -s_ij G(s_i)` (spec §4.4).
///
/// `s_dir` is the directional slip (`s_ix` or `s_iy`), `s_combined` the
/// combined slip `s_i = hypot(s_ix, s_iy)` of the same wheel. The minus sign
/// makes the friction oppose the slip.
#[inline]
pub fn friction_coefficient<T: Scalar>(s_dir: T, s_combined: T, b: T, c: T, d: T) -> T {
    -s_dir * friction_gain(s_combined, b, c, d)
}

/// Euclidean magnitude `sqrt(a² + b²)`, safe for dual numbers at the origin.
///
/// Used for the combined slips `s_i = hypot(s_ix, s_iy)` (spec §4.3), which
/// are exactly zero at the initial state of every maneuver.
///
/// Derivative policy: away from the origin the dual parts are the exact
/// gradient `(a da + b db)/r`. At the origin the magnitude has no derivative
/// (`sqrt` would give `0 * inf = NaN` in the dual parts), so the result is
/// `0` with **zero** dual parts, a subgradient of the norm. In this model the
/// magnitude only enters through `-s_ij G(s_i)`, and `G(s) = G(0) + O(s²)`, so
/// the composition is differentiable at the origin and zero partials give its
/// exact derivative.
///
/// The plain `sqrt(a² + b²)` form (not `f64::hypot`) is used for speed; it
/// could only overflow for slips beyond 1e154.
#[inline]
pub fn hypot<T: Scalar>(a: T, b: T) -> T {
    let r2 = a * a + b * b;
    if r2.value() == 0.0 {
        T::constant(0.0)
    } else {
        r2.sqrt()
    }
}

/// Normal loads `[f_Rz, f_Fz]` from the argument vector of the block the ANN
/// replaces (spec §4.5, paper Eqs. 6-9).
///
/// `v = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R]`, in this exact order
/// (the ANN's input order); the output is rear first, as the ANN's output.
/// Paper form: `A = h (mu_Fx cos δ - mu_Fy sin δ) + l_F`,
/// `f_Rz = m g A / (A - h mu_Rx + l_R)`, `f_Fz = m g - f_Rz`, so the two loads
/// always sum to `m g` exactly.
#[inline]
pub fn normal_loads<T: Scalar>(v: &[T; 9]) -> [T; 2] {
    let [h, mu_fx, delta, mu_fy, l_f, m, g, mu_rx, l_r] = *v;
    let (sd, cd) = delta.sin_cos();
    let a = h * (mu_fx * cd - mu_fy * sd) + l_f;
    let mg = m * g;
    let f_rz = mg * a / (a - h * mu_rx + l_r);
    [f_rz, mg - f_rz]
}

#[cfg(test)]
mod tests {
    use super::*;
    use modia_runtime::num_dual::{Dual64, DualSVec64};

    const B: f64 = 7.0;
    const C: f64 = 1.6;
    const D: f64 = 1.0;

    fn slope(f: impl Fn(Dual64) -> Dual64, x: f64) -> (f64, f64) {
        let y = f(Dual64::with_partials(x, &[1.0]));
        (y.value(), y.partial(0))
    }

    #[test]
    fn smooth_pole_is_c1_at_the_region_edges() {
        let xi = SMOOTH_POLE_HALF_WIDTH;
        for sign in [1.0, -1.0] {
            let edge = sign * xi;
            let inside = edge * (1.0 - 1e-12);
            let outside = edge * (1.0 + 1e-12);
            let (vi, si) = slope(smooth_pole, inside);
            let (vo, so) = slope(smooth_pole, outside);
            let (ve, se) = slope(smooth_pole, edge);
            for v in [vi, vo, ve] {
                assert!(
                    (v - 1.0 / xi).abs() <= 1e-8 * (1.0 / xi),
                    "value {v} at {edge}"
                );
            }
            let expected_slope = -sign / (xi * xi);
            for s in [si, so, se] {
                assert!(
                    (s - expected_slope).abs() <= 1e-8 * expected_slope.abs(),
                    "slope {s} at {edge}"
                );
            }
        }
    }

    #[test]
    fn smooth_pole_values() {
        assert_eq!(smooth_pole(0.0), 1500.0);
        assert_eq!(smooth_pole(2.0), 0.5);
        assert_eq!(smooth_pole(-4.0), 0.25);
        for x in [1e-4, 5e-4, 9.99e-4, 0.1, 3.0] {
            assert_eq!(smooth_pole(x), smooth_pole(-x));
        }
        // Maximum at 0, decreasing in |x|.
        assert!(smooth_pole(5e-4) < 1500.0 && smooth_pole(5e-4) > 1000.0);
        assert_eq!(slope(smooth_pole, 0.0).1, 0.0);
    }

    #[test]
    fn friction_gain_is_finite_and_continuous_at_zero_slip() {
        let (g0, dg0) = slope(|s| friction_gain(s, B.into(), C.into(), D.into()), 0.0);
        assert_eq!(g0, B * C * D);
        assert_eq!(dg0, 0.0);
        // Across the switch to the Taylor form the two forms agree to rounding.
        let t = FRICTION_GAIN_TAYLOR_BELOW;
        let below = friction_gain(t * (1.0 - 1e-9), B, C, D);
        let above = friction_gain(t, B, C, D);
        assert!((below - above).abs() <= 1e-13 * above, "{below} vs {above}");
        // And G(s) s = MF(s) away from zero.
        for s in [1e-5, 0.01, 0.213, 1.0, 50.0] {
            let g = friction_gain(s, B, C, D);
            assert!((g * s - magic_formula(s, B, C, D)).abs() <= 1e-14);
        }
        // The friction peak sits at s* = tan(pi/(2C))/B with MF = D.
        let s_star = (std::f64::consts::PI / (2.0 * C)).tan() / B;
        assert!((magic_formula(s_star, B, C, D) - D).abs() < 1e-14);
        assert!((s_star - 0.213).abs() < 1e-3);
    }

    #[test]
    fn friction_coefficient_at_zero_slip_has_the_limit_derivative() {
        // d/ds_x of -s_x G(hypot(s_x, s_y)) at the origin is -G(0) = -B C D.
        let sx = DualSVec64::<2>::with_partials(0.0, &[1.0, 0.0]);
        let sy = DualSVec64::<2>::with_partials(0.0, &[0.0, 1.0]);
        let s = hypot(sx, sy);
        assert_eq!((s.value(), s.partial(0), s.partial(1)), (0.0, 0.0, 0.0));
        let k = DualSVec64::<2>::constant;
        let mu = friction_coefficient(sx, s, k(B), k(C), k(D));
        assert_eq!(mu.value(), 0.0);
        assert_eq!(mu.partial(0), -B * C * D);
        assert_eq!(mu.partial(1), 0.0);
    }

    #[test]
    fn hypot_matches_std_and_its_gradient() {
        for (a, b) in [(3.0, 4.0), (-0.03, 0.17), (71147.0, 426.0), (1e-9, -2e-9)] {
            let r: f64 = hypot(a, b);
            assert!((r - f64::hypot(a, b)).abs() <= 1e-15 * r);
            let da = DualSVec64::<2>::with_partials(a, &[1.0, 0.0]);
            let db = DualSVec64::<2>::with_partials(b, &[0.0, 1.0]);
            let d = hypot(da, db);
            assert!((d.partial(0) - a / r).abs() <= 1e-14);
            assert!((d.partial(1) - b / r).abs() <= 1e-14);
        }
        assert_eq!(hypot(0.0, -0.0), 0.0);
    }

    #[test]
    fn normal_loads_sum_to_weight_and_match_the_closed_form() {
        let (h, l_f, m, g, l_r) = (0.4, 1.1, 1450.0, 9.81, 1.59);
        let static_loads = normal_loads(&[h, 0.0, 0.0, 0.0, l_f, m, g, 0.0, l_r]);
        assert!((static_loads[0] - 5816.710037174721).abs() < 1e-9);
        assert!((static_loads[1] - 8407.789962825278).abs() < 1e-9);
        let (mu_fx, delta, mu_fy, mu_rx) = (0.16, 0.1, 0.98, -0.12);
        let [f_rz, f_fz] = normal_loads(&[h, mu_fx, delta, mu_fy, l_f, m, g, mu_rx, l_r]);
        assert!((f_rz + f_fz - m * g).abs() <= 1e-11 * m * g);
        let fx = mu_fx * f64::cos(delta) - mu_fy * f64::sin(delta);
        let n = l_f + l_r + h * (fx - mu_rx);
        assert!((f_fz - m * g * (l_r - h * mu_rx) / n).abs() <= 1e-12 * f_fz);
        assert!((f_rz - m * g * (l_f + h * fx) / n).abs() <= 1e-12 * f_rz);
    }
}
