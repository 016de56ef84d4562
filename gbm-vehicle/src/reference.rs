//! The reference model's right-hand side, hand-written in `f64` (spec §4, §5, §6).
//!
//! This is the baseline that the benchmarks compare the `model!`-generated
//! code against, so it is written for speed: straight-line code in the order
//! of spec §4, no allocation, no dynamic dispatch, one `sin_cos` each for ψ
//! and δ (the sine and cosine of ψ+δ follow from the addition theorems).
//! The generic, differentiable version of the same equations is
//! [`crate::hand_written`].

use crate::functions::{friction_gain, hypot, smooth_pole};

/// Initial speed of every maneuver, in m/s (spec §6: `u0 = 30 [1,0,0,0,0,0,1/r_F,1/r_R]`).
pub const INITIAL_SPEED: f64 = 30.0;

/// The physical parameters of the vehicle (spec §5).
///
/// `Default` gives the spec values (Velenis et al. with `D = 1`, `C = 1.6`,
/// `I_z = 2741.9`, `g = 9.81`, drag `w = 30`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleParams {
    /// Vehicle mass `m`, kg.
    pub m: f64,
    /// Yaw inertia `I_z`, kg m² (assumption A2).
    pub i_z: f64,
    /// Distance from the centre of mass to the front axle `l_F`, m.
    pub l_f: f64,
    /// Distance from the centre of mass to the rear axle `l_R`, m.
    pub l_r: f64,
    /// Height of the centre of mass `h`, m.
    pub h: f64,
    /// Front wheel radius `r_F`, m.
    pub r_f: f64,
    /// Rear wheel radius `r_R`, m.
    pub r_r: f64,
    /// Front wheel spin inertia `I_wF`, kg m².
    pub i_wf: f64,
    /// Rear wheel spin inertia `I_wR`, kg m².
    pub i_wr: f64,
    /// Magic-formula stiffness factor `B`.
    pub b: f64,
    /// Magic-formula shape factor `C` (assumption A3).
    pub c: f64,
    /// Magic-formula peak factor `D` (assumption A3).
    pub d: f64,
    /// Gravitational acceleration `g`, m/s².
    pub g: f64,
    /// Linear air-drag coefficient `w`, N s/m.
    pub w: f64,
}

impl VehicleParams {
    /// The values of spec §5.
    pub const SPEC: VehicleParams = VehicleParams {
        m: 1450.0,
        i_z: 2741.9,
        l_f: 1.1,
        l_r: 1.59,
        h: 0.4,
        r_f: 0.3,
        r_r: 0.3,
        i_wf: 1.8,
        i_wr: 1.8,
        b: 7.0,
        c: 1.6,
        d: 1.0,
        g: 9.81,
        w: 30.0,
    };

    /// The initial state `u0` of spec §6: straight along +X at 30 m/s, rolling without slip.
    pub fn initial_state(&self) -> [f64; 8] {
        let v = INITIAL_SPEED;
        [v, 0.0, 0.0, 0.0, 0.0, 0.0, v / self.r_f, v / self.r_r]
    }
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self::SPEC
    }
}

/// The right-hand side together with the intermediate quantities that the
/// spec's test vectors list (`vehicle-rhs-vectors.json`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhsDetail {
    /// `du/dt = [xddot, yddot, psidot, psiddot, xdot, ydot, omegadot_F, omegadot_R]` (§4.11).
    pub du: [f64; 8],
    /// Practical slips `[s_Fx, s_Fy, s_Rx, s_Ry]` (§4.3).
    pub s: [f64; 4],
    /// Combined slips `[s_F, s_R]` (§4.3).
    pub s_combined: [f64; 2],
    /// Friction coefficients `[mu_Fx, mu_Fy, mu_Rx, mu_Ry]` (§4.4).
    pub mu: [f64; 4],
    /// Argument vector of the replaced block, `[h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R]` (§4.5).
    pub v: [f64; 9],
    /// Normal loads `[f_Rz, f_Fz]`, rear first (§4.5).
    pub f_xz: [f64; 2],
}

/// The right-hand side `du/dt` of the reference model at state `u`, steering
/// angle `delta` and wheel torques `t_f`, `t_r` (spec §4; state order of §2).
///
/// Hand-written straight-line `f64` code: the performance baseline for the
/// generated model.
#[inline]
pub fn reference_rhs(
    params: &VehicleParams,
    u: &[f64; 8],
    delta: f64,
    t_f: f64,
    t_r: f64,
) -> [f64; 8] {
    rhs_core(params, u, delta, t_f, t_r).du
}

/// As [`reference_rhs`], also returning the slips, friction coefficients,
/// the replaced block's argument vector and the normal loads (for tests and plots).
pub fn reference_rhs_detail(
    params: &VehicleParams,
    u: &[f64; 8],
    delta: f64,
    t_f: f64,
    t_r: f64,
) -> RhsDetail {
    rhs_core(params, u, delta, t_f, t_r)
}

/// Spec §4 in its order. Inlined into both entry points; in
/// [`reference_rhs`] the unused intermediates are optimised away.
#[inline(always)]
fn rhs_core(p: &VehicleParams, u: &[f64; 8], delta: f64, t_f: f64, t_r: f64) -> RhsDetail {
    let [xdot, ydot, psi, psidot, _x, _y, omega_f, omega_r] = *u;
    let (sp, cp) = psi.sin_cos();
    let (sd, cd) = delta.sin_cos();

    // §4.1 CoM velocity in the body frame.
    let v_x = cp * xdot + sp * ydot;
    let v_y = -sp * xdot + cp * ydot;

    // §4.2 Wheel-centre velocities in the wheel frames.
    let v_yf = v_y + psidot * p.l_f;
    let v_fx = cd * v_x + sd * v_yf;
    let v_fy = -sd * v_x + cd * v_yf;
    let v_rx = v_x;
    let v_ry = v_y - psidot * p.l_r;

    // §4.3 Practical slips with smooth_pole.
    let k_f = smooth_pole(omega_f) / p.r_f;
    let k_r = smooth_pole(omega_r) / p.r_r;
    let s_fx = (v_fx - omega_f * p.r_f) * k_f;
    let s_fy = v_fy * k_f;
    let s_rx = (v_rx - omega_r * p.r_r) * k_r;
    let s_ry = v_ry * k_r;
    let s_f = hypot(s_fx, s_fy);
    let s_r = hypot(s_rx, s_ry);

    // §4.4 Friction coefficients.
    let g_f = friction_gain(s_f, p.b, p.c, p.d);
    let g_r = friction_gain(s_r, p.b, p.c, p.d);
    let mu_fx = -s_fx * g_f;
    let mu_fy = -s_fy * g_f;
    let mu_rx = -s_rx * g_r;
    let mu_ry = -s_ry * g_r;

    // §4.5 Normal loads (paper form).
    let a = p.h * (mu_fx * cd - mu_fy * sd) + p.l_f;
    let mg = p.m * p.g;
    let f_rz = mg * a / (a - p.h * mu_rx + p.l_r);
    let f_fz = mg - f_rz;

    // §4.7 Tyre forces, wheel frames, then world frame.
    let f_fx = mu_fx * f_fz;
    let f_fy = mu_fy * f_fz;
    let f_rx = mu_rx * f_rz;
    let f_ry = mu_ry * f_rz;
    let cpd = cp * cd - sp * sd;
    let spd = sp * cd + cp * sd;
    let big_fx = f_fx * cpd - f_fy * spd + f_rx * cp - f_ry * sp;
    let big_fy = f_fx * spd + f_fy * cpd + f_rx * sp + f_ry * cp;

    // §4.8-§4.10 Translation with drag, yaw, wheel spin.
    let xddot = (big_fx - p.w * xdot) / p.m;
    let yddot = (big_fy - p.w * ydot) / p.m;
    let psiddot = ((f_fy * cd + f_fx * sd) * p.l_f - f_ry * p.l_r) / p.i_z;
    let omegadot_f = (t_f - f_fx * p.r_f) / p.i_wf;
    let omegadot_r = (t_r - f_rx * p.r_r) / p.i_wr;

    RhsDetail {
        du: [
            xddot, yddot, psidot, psiddot, xdot, ydot, omegadot_f, omegadot_r,
        ],
        s: [s_fx, s_fy, s_rx, s_ry],
        s_combined: [s_f, s_r],
        mu: [mu_fx, mu_fy, mu_rx, mu_ry],
        v: [p.h, mu_fx, delta, mu_fy, p.l_f, p.m, p.g, mu_rx, p.l_r],
        f_xz: [f_rz, f_fz],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_state_and_static_loads_follow_the_spec() {
        let p = VehicleParams::default();
        assert_eq!(
            p.initial_state(),
            [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 100.0, 100.0]
        );
        let d = reference_rhs_detail(&p, &p.initial_state(), 0.0, 0.0, 0.0);
        assert!((d.f_xz[0] - 5816.710037174721).abs() < 1e-9);
        assert!((d.f_xz[1] - 8407.789962825278).abs() < 1e-9);
        // Rolling without slip and without torque: only the drag decelerates.
        assert_eq!(d.s, [0.0; 4]);
        assert!((d.du[0] + 30.0 * 30.0 / 1450.0).abs() < 1e-15);
    }
}
