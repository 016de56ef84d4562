//! The reference (and grey-box) vehicle as a hand-written [`Model`].
//!
//! The same equations as [`crate::reference`] (spec §4), generic over the
//! scalar so a whole simulation can run in dual numbers, with the DLC
//! steering of spec §7 computed from time and the maneuver parameters. It lets
//! the runtime's solvers, sensitivities and training run on the vehicle
//! before (and independently of) the `model!` version, and is the baseline the
//! generated model is compared against.
//!
//! The block of spec §4.5 (the normal loads) is slot 0: with the slot set
//! `&()` it is the physics ([`normal_loads`]), and a slot set that answers
//! slot 0 replaces it (the grey-box model of spec §9). The slot's inputs are
//! `v = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R]`, its outputs
//! `[f_Rz, f_Fz]`, and its weights are the entries of the parameter vector
//! after the [`N_PARAMETERS`] physical ones.

use crate::functions::{friction_gain, hypot, normal_loads, smooth_pole};
use crate::maneuver::{Maneuver, steering};
use crate::reference::{INITIAL_SPEED, VehicleParams};
use modia_runtime::{Model, ModelError, Scalar, Slots, Structure};

/// Indices into the flat parameter vector of [`HandWrittenVehicle`], in the
/// order of [`Model::PARAMETERS`].
pub mod par {
    /// Vehicle mass `m`.
    pub const M: usize = 0;
    /// Yaw inertia `I_z`.
    pub const I_Z: usize = 1;
    /// CoM to front axle `l_F`.
    pub const L_F: usize = 2;
    /// CoM to rear axle `l_R`.
    pub const L_R: usize = 3;
    /// CoM height `h`.
    pub const H: usize = 4;
    /// Front wheel radius `r_F`.
    pub const R_F: usize = 5;
    /// Rear wheel radius `r_R`.
    pub const R_R: usize = 6;
    /// Front wheel spin inertia `I_wF`.
    pub const I_WF: usize = 7;
    /// Rear wheel spin inertia `I_wR`.
    pub const I_WR: usize = 8;
    /// Magic-formula `B`.
    pub const B: usize = 9;
    /// Magic-formula `C`.
    pub const C: usize = 10;
    /// Magic-formula `D`.
    pub const D: usize = 11;
    /// Gravity `g`.
    pub const G: usize = 12;
    /// Air-drag coefficient `w`.
    pub const W: usize = 13;
    /// Peak steering angle `delta_max`.
    pub const DELTA_MAX: usize = 14;
    /// Pulse duration `T_turn`.
    pub const T_TURN: usize = 15;
    /// Lane-switch time `S_switch`.
    pub const S_SWITCH: usize = 16;
    /// Time on the oncoming lane `O_oncoming`.
    pub const O_ONCOMING: usize = 17;
    /// Front drive torque `T_F`.
    pub const T_F: usize = 18;
    /// Rear drive torque `T_R`.
    pub const T_R: usize = 19;
}

/// Number of physical parameters; slot-0 weights, if any, follow them in `p`.
pub const N_PARAMETERS: usize = 20;

/// Number of signals written by [`Model::observe`].
pub const N_VARIABLES: usize = 31;

const STATES: &[&str] = &[
    "xdot", "ydot", "psi", "psidot", "x", "y", "omega_F", "omega_R",
];

static STRUCTURE: Structure = Structure::states_only(STATES);

/// The vehicle of spec §4 with the DLC inputs of spec §7, written by hand.
///
/// The fields give the default parameter vector ([`Model::resolve_parameters`]);
/// `Default` is the spec's vehicle on maneuver p1 with `T_R = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandWrittenVehicle {
    /// Physical vehicle parameters (spec §5).
    pub params: VehicleParams,
    /// Steering profile and front torque (spec §8).
    pub maneuver: Maneuver,
    /// Constant rear torque `T_R` (0 in every maneuver of the paper).
    pub torque_rear: f64,
}

impl Default for HandWrittenVehicle {
    fn default() -> Self {
        Self::new(VehicleParams::SPEC, Maneuver::P1)
    }
}

impl HandWrittenVehicle {
    /// The vehicle `params` driving `maneuver`, with `T_R = 0`.
    pub fn new(params: VehicleParams, maneuver: Maneuver) -> Self {
        HandWrittenVehicle {
            params,
            maneuver,
            torque_rear: 0.0,
        }
    }

    /// The spec's vehicle on `maneuver`.
    pub fn on(maneuver: Maneuver) -> Self {
        Self::new(VehicleParams::SPEC, maneuver)
    }

    /// The default flat parameter vector, in the order of [`Model::PARAMETERS`].
    pub fn parameter_vector(&self) -> [f64; N_PARAMETERS] {
        let v = &self.params;
        let m = &self.maneuver;
        [
            v.m,
            v.i_z,
            v.l_f,
            v.l_r,
            v.h,
            v.r_f,
            v.r_r,
            v.i_wf,
            v.i_wr,
            v.b,
            v.c,
            v.d,
            v.g,
            v.w,
            m.delta_max,
            m.turn_time,
            m.switch_time,
            m.oncoming_time,
            m.torque_front,
            self.torque_rear,
        ]
    }
}

/// Every signal of the vehicle at one point, in the scalar type `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleSignals<T> {
    /// Steering angle δ.
    pub delta: T,
    /// Body-frame CoM velocity `[v_x, v_y]` (§4.1).
    pub v_body: [T; 2],
    /// Practical slips `[s_Fx, s_Fy, s_Rx, s_Ry]` (§4.3).
    pub s: [T; 4],
    /// Combined slips `[s_F, s_R]` (§4.3).
    pub s_combined: [T; 2],
    /// Friction coefficients `[mu_Fx, mu_Fy, mu_Rx, mu_Ry]` (§4.4).
    pub mu: [T; 4],
    /// Slot-0 inputs `[h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R]` (§4.5).
    pub v: [T; 9],
    /// Normal loads `[f_Rz, f_Fz]` (physics or slot 0).
    pub f_xz: [T; 2],
    /// State derivatives, in the state order (§4.11).
    pub du: [T; 8],
}

/// The vehicle's equations (spec §4) at state `x` for given inputs `delta`,
/// `t_f`, `t_r`, generic over the scalar.
///
/// `p` is the flat parameter vector of [`HandWrittenVehicle`]: the first 14
/// entries (`m` .. `w`) are read here, the maneuver entries are not (the
/// inputs are passed in), and `p[N_PARAMETERS..]`, if present, are slot 0's
/// weights. `x` holds at least the 8 states. Used by
/// [`HandWrittenVehicle`]'s `derivatives` and `observe`; public so the
/// equations can be checked at any steering angle.
#[inline]
pub fn vehicle_signals<T: Scalar, S: Slots>(
    p: &[T],
    x: &[T],
    delta: T,
    t_f: T,
    t_r: T,
    slots: &S,
) -> VehicleSignals<T> {
    let (m, i_z, l_f, l_r, h) = (p[par::M], p[par::I_Z], p[par::L_F], p[par::L_R], p[par::H]);
    let (r_f, r_r, i_wf, i_wr) = (p[par::R_F], p[par::R_R], p[par::I_WF], p[par::I_WR]);
    let (b, c, d, g, w) = (p[par::B], p[par::C], p[par::D], p[par::G], p[par::W]);
    let (xdot, ydot, psi, psidot, omega_f, omega_r) = (x[0], x[1], x[2], x[3], x[6], x[7]);

    let (sp, cp) = psi.sin_cos();
    let (sd, cd) = delta.sin_cos();

    // §4.1
    let v_x = cp * xdot + sp * ydot;
    let v_y = cp * ydot - sp * xdot;
    // §4.2
    let v_yf = v_y + psidot * l_f;
    let v_fx = cd * v_x + sd * v_yf;
    let v_fy = cd * v_yf - sd * v_x;
    let v_rx = v_x;
    let v_ry = v_y - psidot * l_r;
    // §4.3
    let k_f = smooth_pole(omega_f) / r_f;
    let k_r = smooth_pole(omega_r) / r_r;
    let s_fx = (v_fx - omega_f * r_f) * k_f;
    let s_fy = v_fy * k_f;
    let s_rx = (v_rx - omega_r * r_r) * k_r;
    let s_ry = v_ry * k_r;
    let s_f = hypot(s_fx, s_fy);
    let s_r = hypot(s_rx, s_ry);
    // §4.4
    let g_f = friction_gain(s_f, b, c, d);
    let g_r = friction_gain(s_r, b, c, d);
    let mu_fx = -s_fx * g_f;
    let mu_fy = -s_fy * g_f;
    let mu_rx = -s_rx * g_r;
    let mu_ry = -s_ry * g_r;
    // §4.5, slot 0
    let v = [h, mu_fx, delta, mu_fy, l_f, m, g, mu_rx, l_r];
    let weights = p.get(N_PARAMETERS..).unwrap_or(&[]);
    let mut f_xz = [T::constant(0.0); 2];
    if slots.needs_physics(0) {
        f_xz = normal_loads(&v);
    }
    slots.eval(0, &v, weights, &mut f_xz);
    let [f_rz, f_fz] = f_xz;
    // §4.7
    let f_fx = mu_fx * f_fz;
    let f_fy = mu_fy * f_fz;
    let f_rx = mu_rx * f_rz;
    let f_ry = mu_ry * f_rz;
    let cpd = cp * cd - sp * sd;
    let spd = sp * cd + cp * sd;
    let big_fx = f_fx * cpd - f_fy * spd + f_rx * cp - f_ry * sp;
    let big_fy = f_fx * spd + f_fy * cpd + f_rx * sp + f_ry * cp;
    // §4.8-§4.10
    let xddot = (big_fx - w * xdot) / m;
    let yddot = (big_fy - w * ydot) / m;
    let psiddot = ((f_fy * cd + f_fx * sd) * l_f - f_ry * l_r) / i_z;
    let omegadot_f = (t_f - f_fx * r_f) / i_wf;
    let omegadot_r = (t_r - f_rx * r_r) / i_wr;

    VehicleSignals {
        delta,
        v_body: [v_x, v_y],
        s: [s_fx, s_fy, s_rx, s_ry],
        s_combined: [s_f, s_r],
        mu: [mu_fx, mu_fy, mu_rx, mu_ry],
        v,
        f_xz,
        du: [
            xddot, yddot, psidot, psiddot, xdot, ydot, omegadot_f, omegadot_r,
        ],
    }
}

/// Checks the slice lengths, computes the inputs at `t`, and evaluates.
#[inline]
fn signals_at<T: Scalar, S: Slots>(
    t: T,
    x: &[T],
    p: &[T],
    slots: &S,
) -> Result<VehicleSignals<T>, ModelError> {
    if p.len() < N_PARAMETERS || x.len() < STATES.len() {
        return Err(ModelError::Evaluation {
            message: format!(
                "HandWrittenVehicle needs {N_PARAMETERS} parameters and {} states, got {} and {}",
                STATES.len(),
                p.len(),
                x.len()
            ),
        });
    }
    let delta = steering(
        t,
        p[par::DELTA_MAX],
        p[par::T_TURN],
        p[par::S_SWITCH],
        p[par::O_ONCOMING],
    );
    Ok(vehicle_signals(
        p,
        x,
        delta,
        p[par::T_F],
        p[par::T_R],
        slots,
    ))
}

impl Model for HandWrittenVehicle {
    const NAME: &'static str = "HandWrittenVehicle";
    const STATES: &'static [&'static str] = STATES;
    const PARAMETERS: &'static [&'static str] = &[
        "m",
        "I_z",
        "l_F",
        "l_R",
        "h",
        "r_F",
        "r_R",
        "I_wF",
        "I_wR",
        "B",
        "C",
        "D",
        "g",
        "w",
        "delta_max",
        "T_turn",
        "S_switch",
        "O_oncoming",
        "T_F",
        "T_R",
    ];
    const VARIABLES: &'static [&'static str] = &[
        "xdot",
        "ydot",
        "psi",
        "psidot",
        "x",
        "y",
        "omega_F",
        "omega_R",
        "delta",
        "v_x",
        "v_y",
        "s_Fx",
        "s_Fy",
        "s_Rx",
        "s_Ry",
        "s_F",
        "s_R",
        "mu_Fx",
        "mu_Fy",
        "mu_Rx",
        "mu_Ry",
        "f_Rz",
        "f_Fz",
        "der(xdot)",
        "der(ydot)",
        "der(psi)",
        "der(psidot)",
        "der(x)",
        "der(y)",
        "der(omega_F)",
        "der(omega_R)",
    ];
    /// Not generated: the source file of this hand-written model.
    const SOURCE: &'static str = include_str!("hand_written.rs");

    /// Every parameter defaults to this value's field; no defaults depend on
    /// other parameters. Entries of `p` beyond [`N_PARAMETERS`] (slot weights)
    /// are left untouched.
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        let defaults = self.parameter_vector();
        for (i, (slot, default)) in p.iter_mut().zip(defaults).enumerate() {
            *slot = given.get(i).copied().flatten().unwrap_or(default);
        }
    }

    /// `u0 = 30 [1, 0, 0, 0, 0, 0, 1/r_F, 1/r_R]` (spec §6).
    fn initial_state<T: Scalar>(&self, p: &[T], x0: &mut [T]) {
        let v0 = T::constant(INITIAL_SPEED);
        let zero = T::constant(0.0);
        x0[..8].copy_from_slice(&[
            v0,
            zero,
            zero,
            zero,
            zero,
            zero,
            v0 / p[par::R_F],
            v0 / p[par::R_R],
        ]);
    }

    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        slots: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        let sig = signals_at(t, x, p, slots)?;
        dx[..8].copy_from_slice(&sig.du);
        Ok(())
    }

    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        slots: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        let sig = signals_at(t, x, p, slots)?;
        let [v_x, v_y] = sig.v_body;
        let algebraic = [sig.delta, v_x, v_y];
        let parts: [&[T]; 7] = [
            &x[..8],
            &algebraic,
            &sig.s,
            &sig.s_combined,
            &sig.mu,
            &sig.f_xz,
            &sig.du,
        ];
        let mut k = 0;
        for part in parts {
            out[k..k + part.len()].copy_from_slice(part);
            k += part.len();
        }
        debug_assert_eq!(k, N_VARIABLES);
        Ok(())
    }

    /// The pulse ends of the DLC (spec §7) for the maneuver in `p`, at any time `> 0`.
    fn time_events(&self, p: &[f64]) -> Vec<f64> {
        let m = Maneuver {
            delta_max: p[par::DELTA_MAX],
            turn_time: p[par::T_TURN],
            switch_time: p[par::S_SWITCH],
            oncoming_time: p[par::O_ONCOMING],
            torque_front: p[par::T_F],
        };
        m.breakpoints(f64::INFINITY)
    }

    /// No causalization took place: no equations or blocks, just the states.
    fn structure(&self) -> &'static Structure {
        &STRUCTURE
    }
}
