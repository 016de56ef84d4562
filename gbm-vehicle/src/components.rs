//! The vehicle of spec §4 built from components, as the paper models it: a
//! [`Driver`] that sets the steering angle and the drive torques, a
//! [`Chassis`] (the planar rigid body), two [`Wheel`]s with the tyre law and
//! wheel spin, and the [`LoadTransfer`] that gives the wheels their normal
//! loads, connected through connectors: each wheel's [`Axle`] to the
//! chassis (velocity and force in the body frame), its [`WheelLoad`] to the
//! load transfer (normal load and friction coefficients), its [`Signal`]s
//! to the driver.
//!
//! [`ComponentVehicle`] is the paper's grey box: the load transfer's three
//! equations form the slot `load.fxz` with the paper's inputs, exactly as
//! in the flat [`crate::VehicleReference`]; with the slot set `()` it is
//! the reference model. [`ComponentInvariant`] uses the load transfer whose
//! rear load alone is the slot `load.frz`. Each equation is written so that
//! its arithmetic is the flat model's operation for operation (the rear
//! wheel is a wheel steered by 0 rad), so the two models agree to rounding.
//! The top level names the quantities the experiment reads (`x`, `y`,
//! `psi`, the loads `f_Rz`, `f_Fz`, the steering angle `delta` and the
//! friction coefficients the loads depend on), and holds
//! the flat model's parameters under the flat model's names, handed down to
//! the components, so a maneuver is set as on the flat model.

use crate::functions::{friction_gain, hypot, smooth_pole};
use crate::maneuver::steering;

modia_runtime::model! {
    /// A point of the chassis where an axle sits: its velocity and the
    /// force that acts on the component at it, both in the body frame.
    pub connector Axle { potential v_x, v_y; flow f_x, f_y; }

    /// What a wheel and the load transfer exchange: the wheel's normal load
    /// and its friction coefficients in the wheel frame.
    pub connector WheelLoad { potential f_z, mu_x, mu_y; }

    /// A real signal: a steering angle in rad or a torque in N·m.
    pub connector Signal { potential s; }

    /// The driver of spec §7: the double-lane-change steering angle of the
    /// front wheels (`delta`) as a function of time and the maneuver's
    /// parameters, the rear wheels kept straight (`delta_R`), and constant
    /// drive torques at the front and rear wheels.
    pub model Driver {
        param delta_max = 0.39269908169872414, T_turn = 1.0, S_switch = 1.0, O_oncoming = 2.0;
        param T_F = 1000.0, T_R = 0.0;
        delta: Signal;
        delta_R: Signal;
        tau_F: Signal;
        tau_R: Signal;
        equations {
            delta.s = steering(time, delta_max, T_turn, S_switch, O_oncoming);
            delta_R.s = 0.0;
            tau_F.s = T_F;
            tau_R.s = T_R;
        }
    }

    /// The chassis (spec §4.1, §4.8-4.10): a planar rigid body of mass `m`
    /// and yaw inertia `I_z` with viscous drag `w`, in world-frame
    /// velocities, carrying an axle `l_F` ahead of and one `l_R` behind its
    /// centre of mass.
    pub model Chassis {
        param m = 1450.0, I_z = 2741.9, l_F = 1.1, l_R = 1.59, w = 30.0, v0 = 30.0;
        front: Axle;
        rear: Axle;
        var xdot(init = v0), ydot(init = 0.0), psi(init = 0.0), psidot(init = 0.0);
        var x(init = 0.0), y(init = 0.0);
        var v_x, v_y, F_x, F_y, F_X, F_Y;
        equations {
            // The velocity in the body frame, and at the axles.
            v_x = cos(psi) * xdot + sin(psi) * ydot;
            v_y = -sin(psi) * xdot + cos(psi) * ydot;
            front.v_x = v_x;
            front.v_y = v_y + psidot * l_F;
            rear.v_x = v_x;
            rear.v_y = v_y - psidot * l_R;
            // The axles' forces in the body frame, then in the world frame.
            F_x = front.f_x + rear.f_x;
            F_y = front.f_y + rear.f_y;
            F_X = cos(psi) * F_x - sin(psi) * F_y;
            F_Y = sin(psi) * F_x + cos(psi) * F_y;
            m * der(xdot) = F_X - w * xdot;
            m * der(ydot) = F_Y - w * ydot;
            der(psi) = psidot;
            I_z * der(psidot) = front.f_y * l_F - rear.f_y * l_R;
            der(x) = xdot;
            der(y) = ydot;
        }
    }

    /// A wheel (spec §4.2-4.4, §4.7, §4.10): steered by the angle `delta`,
    /// driven by the torque `tau`, with the smooth-pole practical slips,
    /// the combined-slip magic formula, and its spin `omega`. Its tyre
    /// force, rotated into the body frame, acts on the chassis at `axle`.
    pub model Wheel {
        param r = 0.3, I_w = 1.8, B = 7.0, C = 1.6, D = 1.0;
        axle: Axle;
        load: WheelLoad;
        delta: Signal;
        tau: Signal;
        var omega(init = 100.0), V_x, V_y, s_x, s_y, s, f_x, f_y;
        equations {
            // The axle's velocity in the wheel frame.
            V_x = cos(delta.s) * axle.v_x + sin(delta.s) * axle.v_y;
            V_y = -sin(delta.s) * axle.v_x + cos(delta.s) * axle.v_y;
            s_x = (V_x - omega * r) * (smooth_pole(omega) / r);
            s_y = V_y * (smooth_pole(omega) / r);
            s = hypot(s_x, s_y);
            load.mu_x = -s_x * friction_gain(s, B, C, D);
            load.mu_y = -s_y * friction_gain(s, B, C, D);
            f_x = load.mu_x * load.f_z;
            f_y = load.mu_y * load.f_z;
            // The tyre force on the chassis in the body frame; the axle
            // pushes back on the (massless) wheel with the opposite force.
            -axle.f_x = f_x * cos(delta.s) - f_y * sin(delta.s);
            -axle.f_y = f_x * sin(delta.s) + f_y * cos(delta.s);
            I_w * der(omega) = tau.s - f_x * r;
        }
    }

    /// The quasi-static load transfer of spec §4.5: the normal loads of the
    /// front and rear wheels from their friction coefficients and the
    /// steering angle, at the paper's names (`mu_Fx`, `mu_Fy`, `mu_Rx`,
    /// `delta`) so that a slot can take them as inputs.
    pub model LoadTransfer {
        param m = 1450.0, g = 9.81, h = 0.4, l_F = 1.1, l_R = 1.59;
        front: WheelLoad;
        rear: WheelLoad;
        steering: Signal;
        var delta, mu_Fx, mu_Fy, mu_Rx, A, f_Rz, f_Fz;
        equations {
            delta = steering.s;
            mu_Fx = front.mu_x;
            mu_Fy = front.mu_y;
            mu_Rx = rear.mu_x;
            #[name(load_transfer)]
            A = h * (mu_Fx * cos(delta) - mu_Fy * sin(delta)) + l_F;
            #[name(rear_load)]
            f_Rz = m * g * A / (A - h * mu_Rx + l_R);
            #[name(front_load)]
            f_Fz = m * g - f_Rz;
            front.f_z = f_Fz;
            rear.f_z = f_Rz;
        }
    }

    /// The load transfer of the paper's grey box (spec §9): both normal
    /// loads form the slot `fxz`, with the paper's input order (Eq. 9).
    pub model NetworkLoads {
        extends LoadTransfer;
        #[replace_with_ann(fxz, inputs = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R])]
        tag load_transfer, rear_load, front_load;
    }

    /// The invariant-preserving load transfer: the slot `frz` predicts the
    /// rear load only, and the front load `m g − f_Rz` stays physics.
    pub model NetworkRearLoad {
        extends LoadTransfer;
        #[replace_with_ann(frz, inputs = [h, mu_Fx, delta, mu_Fy, l_F, m, g, mu_Rx, l_R])]
        tag load_transfer, rear_load;
    }

    /// The paper's grey box built from components: the driver, the
    /// chassis, the two wheels and the [`NetworkLoads`] load transfer
    /// (slot `load.fxz`), connected, with the flat model's parameters
    /// handed down and its names for the chassis' motion, the steering
    /// angle, the friction coefficients and the normal loads; with the slot
    /// set `()` the reference model.
    pub model ComponentVehicle {
        param m = 1450.0, I_z = 2741.9, l_F = 1.1, l_R = 1.59, h = 0.4;
        param r_F = 0.3, r_R = 0.3, I_wF = 1.8, I_wR = 1.8;
        param B = 7.0, C = 1.6, D = 1.0, g = 9.81, w = 30.0;
        param delta_max = 0.39269908169872414, T_turn = 1.0, S_switch = 1.0, O_oncoming = 2.0;
        param T_F = 1000.0, T_R = 0.0;
        param v0 = 30.0;
        driver: Driver(delta_max = delta_max, T_turn = T_turn, S_switch = S_switch,
                       O_oncoming = O_oncoming, T_F = T_F, T_R = T_R);
        chassis: Chassis(m = m, I_z = I_z, l_F = l_F, l_R = l_R, w = w, v0 = v0);
        front: Wheel(r = r_F, I_w = I_wF, B = B, C = C, D = D, omega(init = v0 / r_F));
        rear: Wheel(r = r_R, I_w = I_wR, B = B, C = C, D = D, omega(init = v0 / r_R));
        load: NetworkLoads(m = m, g = g, h = h, l_F = l_F, l_R = l_R);
        var x, y, psi, delta, mu_Fx, mu_Fy, mu_Rx, f_Rz, f_Fz;
        equations {
            x = chassis.x;
            y = chassis.y;
            psi = chassis.psi;
            delta = load.delta;
            mu_Fx = load.mu_Fx;
            mu_Fy = load.mu_Fy;
            mu_Rx = load.mu_Rx;
            f_Rz = load.f_Rz;
            f_Fz = load.f_Fz;
        }
        connect(chassis.front, front.axle);
        connect(chassis.rear, rear.axle);
        connect(driver.delta, front.delta, load.steering);
        connect(driver.delta_R, rear.delta);
        connect(driver.tau_F, front.tau);
        connect(driver.tau_R, rear.tau);
        connect(load.front, front.load);
        connect(load.rear, rear.load);
    }

    /// The invariant-preserving grey box built from components:
    /// [`ComponentVehicle`] with its load transfer replaced by
    /// [`NetworkRearLoad`] (slot `load.frz`), with the same modifications.
    pub model ComponentInvariant {
        extends ComponentVehicle(replace load: NetworkRearLoad);
    }
}
