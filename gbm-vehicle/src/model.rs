//! The reference vehicle model (spec §4) written in the modeling language:
//! the physics without tags ([`VehiclePhysics`]), and two grey boxes that
//! extend it by tagging inherited equations. [`VehicleReference`] tags the
//! three normal-load equations as the paper's slot `fxz` (both loads from
//! the network; with the slot set `()` it is the reference model);
//! [`VehicleInvariant`] tags only the rear load, so that the network
//! predicts `f_Rz` and `f_Fz = m g − f_Rz` stays physics.
//!
//! Equations are in the spec's notation and in no particular order: the
//! `model!` compiler sorts them. The steering angle is a user function of
//! time and the maneuver parameters, so the maneuver is changed at run time
//! by setting `delta_max`, `T_turn`, `S_switch`, `O_oncoming` and `T_F`.

use crate::functions::{friction_gain, hypot, smooth_pole};
use crate::maneuver::steering;

modia_runtime::model! {
    /// The planar single-track vehicle of the seed paper with world-frame
    /// velocities, smooth-pole slips, combined-slip magic-formula friction,
    /// quasi-static load transfer and wheel-spin dynamics (spec §4), driving
    /// the double lane change of maneuver p1 by default.
    pub model VehiclePhysics {
        param m = 1450.0, I_z = 2741.9, l_F = 1.1, l_R = 1.59, h = 0.4;
        param r_F = 0.3, r_R = 0.3, I_wF = 1.8, I_wR = 1.8;
        param B = 7.0, C = 1.6, D = 1.0, g = 9.81, w = 30.0;
        param delta_max = 0.39269908169872414, T_turn = 1.0, S_switch = 1.0, O_oncoming = 2.0;
        param T_F = 1000.0, T_R = 0.0;
        param v0 = 30.0;

        // States, in the spec's order u = [xdot, ydot, psi, psidot, x, y, omega_F, omega_R].
        var xdot(init = v0), ydot(init = 0.0), psi(init = 0.0), psidot(init = 0.0);
        var x(init = 0.0), y(init = 0.0), omega_F(init = v0 / r_F), omega_R(init = v0 / r_R);
        var delta, v_x, v_y, V_Fx, V_Fy, V_Rx, V_Ry;
        var s_Fx, s_Fy, s_Rx, s_Ry, s_F, s_R, mu_Fx, mu_Fy, mu_Rx, mu_Ry;
        var A, f_Rz, f_Fz, f_Fx, f_Fy, f_Rx, f_Ry, F_x, F_y, F_X, F_Y;

        equations {
            // §7: steering input.
            delta = steering(time, delta_max, T_turn, S_switch, O_oncoming);
            // §4.1-4.2: velocities in the body and wheel frames.
            v_x = cos(psi) * xdot + sin(psi) * ydot;
            v_y = -sin(psi) * xdot + cos(psi) * ydot;
            V_Fx = cos(delta) * v_x + sin(delta) * (v_y + psidot * l_F);
            V_Fy = -sin(delta) * v_x + cos(delta) * (v_y + psidot * l_F);
            V_Rx = v_x;
            V_Ry = v_y - psidot * l_R;
            // §4.3: practical slips.
            s_Fx = (V_Fx - omega_F * r_F) * (smooth_pole(omega_F) / r_F);
            s_Fy = V_Fy * (smooth_pole(omega_F) / r_F);
            s_Rx = (V_Rx - omega_R * r_R) * (smooth_pole(omega_R) / r_R);
            s_Ry = V_Ry * (smooth_pole(omega_R) / r_R);
            s_F = hypot(s_Fx, s_Fy);
            s_R = hypot(s_Rx, s_Ry);
            // §4.4: friction coefficients, mu_ij = -s_ij * G(s_i).
            mu_Fx = -s_Fx * friction_gain(s_F, B, C, D);
            mu_Fy = -s_Fy * friction_gain(s_F, B, C, D);
            mu_Rx = -s_Rx * friction_gain(s_R, B, C, D);
            mu_Ry = -s_Ry * friction_gain(s_R, B, C, D);
            // §4.5: normal loads, which the grey boxes below replace (§9).
            #[name(load_transfer)]
            A = h * (mu_Fx * cos(delta) - mu_Fy * sin(delta)) + l_F;
            #[name(rear_load)]
            f_Rz = m * g * A / (A - h * mu_Rx + l_R);
            #[name(front_load)]
            f_Fz = m * g - f_Rz;
            // §4.7: tyre forces.
            f_Fx = mu_Fx * f_Fz;
            f_Fy = mu_Fy * f_Fz;
            f_Rx = mu_Rx * f_Rz;
            f_Ry = mu_Ry * f_Rz;
            // The tyre forces in the body frame (F_x as in §4.6), then rotated
            // by psi into the world frame: the same F_X, F_Y as §4.7.
            F_x = f_Fx * cos(delta) - f_Fy * sin(delta) + f_Rx;
            F_y = f_Fx * sin(delta) + f_Fy * cos(delta) + f_Ry;
            F_X = cos(psi) * F_x - sin(psi) * F_y;
            F_Y = sin(psi) * F_x + cos(psi) * F_y;
            // §4.8-4.10: dynamics.
            m * der(xdot) = F_X - w * xdot;
            m * der(ydot) = F_Y - w * ydot;
            der(psi) = psidot;
            I_z * der(psidot) = (f_Fy * cos(delta) + f_Fx * sin(delta)) * l_F - f_Ry * l_R;
            der(x) = xdot;
            der(y) = ydot;
            I_wF * der(omega_F) = T_F - f_Fx * r_F;
            I_wR * der(omega_R) = T_R - f_Rx * r_R;
        }
    }

    /// The paper's grey box (spec §9): both normal loads form the slot
    /// `fxz`, with the paper's input order (Eq. 9); with the slot set `()`
    /// the reference model.
    pub model VehicleReference {
        extends VehiclePhysics;
        #[replace_with_ann(fxz, inputs = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R])]
        tag load_transfer, rear_load, front_load;
    }

    /// The invariant-preserving grey box: the slot `frz` predicts the rear
    /// load only (the same inputs), and the front load `m g − f_Rz` stays
    /// physics, so the loads add up to the weight on every trajectory.
    pub model VehicleInvariant {
        extends VehiclePhysics;
        #[replace_with_ann(frz, inputs = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R])]
        tag load_transfer, rear_load;
    }
}
