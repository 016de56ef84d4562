//! The generated reverse-mode code (`Model::derivatives_vjp`) of every
//! built-in function and of slots outside loops against vector–Jacobian
//! products computed independently in forward mode, and the library
//! components that no other test model uses (the loops are checked in
//! `loops.rs` and `slot_loops.rs`, every other test model in its file).

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Residual};
use modia_runtime::library::electrical::{
    Capacitor, ConstantCurrent, Ground, Inductor, Resistor, SineVoltage,
};
use modia_runtime::library::{blocks, rotational, translational};
use modia_runtime::{Scalar, model};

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

model! {
    /// The electrical components the other tests leave out: a sine source
    /// drives a series resistor and inductor into a capacitor that a
    /// constant current discharges.
    pub model RlcCircuit {
        source: SineVoltage(V = 2.0, f = 0.7, phase = 0.3, offset = 0.1);
        load: ConstantCurrent(I = 0.05);
        R: Resistor(R = 3.0);
        L: Inductor(L = 0.4, i(init = 0.1));
        C: Capacitor(C = 0.2, v(init = 0.5));
        ground: Ground;
        connect(source.p, R.p);
        connect(R.n, L.p);
        connect(L.n, C.p, load.p);
        connect(C.n, load.n, source.n, ground.p);
    }

    /// A sine torque from a signal block drives a small inertia, an ideal
    /// gear and a large inertia on a damped spring (index reduction joins
    /// the two inertias).
    pub model GearDrive {
        signal: blocks::Sine(amplitude = 3.0, f = 0.5, phase = 0.2, start_time = 0.3);
        motor: rotational::Torque;
        J1: rotational::Inertia(J = 0.01);
        gear: rotational::IdealGear(ratio = 4.0);
        J2: rotational::Inertia(J = 2.0, phi(init = 0.1), w(init = 0.2));
        spring: rotational::Spring(c = 5.0, phi_rel0 = 0.05);
        damper: rotational::Damper(d = 0.3);
        fixed: rotational::Fixed;
        connect(signal.y, motor.tau);
        connect(motor.flange, J1.flange_a);
        connect(J1.flange_b, gear.flange_a);
        connect(gear.flange_b, J2.flange_a);
        connect(J2.flange_b, spring.flange_b, damper.flange_b);
        connect(spring.flange_a, damper.flange_a, fixed.flange);
    }

    /// A step through a gain and a first-order lag pushes a mass on a
    /// spring; an integrator sums the push.
    pub model LaggedPush {
        step: blocks::Step(height = 2.0, offset = 0.5, start_time = 0.4);
        gain: blocks::Gain(k = 1.5);
        lag: blocks::FirstOrder(k = 0.8, T = 0.3, x(init = 0.2));
        sum: blocks::Integrator(k = 2.0, x(init = 0.1));
        push: translational::Force;
        mass: translational::Mass(m = 1.5, s(init = 0.1), v(init = 0.3));
        spring: translational::Spring(c = 4.0, s_rel0 = 0.2);
        wall: translational::Fixed;
        connect(step.y, gain.u);
        connect(gain.y, lag.u);
        connect(lag.y, push.f, sum.u);
        connect(push.flange, mass.flange_b);
        connect(mass.flange_a, spring.flange_b);
        connect(spring.flange_a, wall.flange);
    }
}

#[test]
fn builtins_ifs_and_user_functions_match_dual_numbers() {
    vjp_check::check(&Builtins, &(), 1);
}

#[test]
fn slots_by_network_physics_and_residual_match_dual_numbers() {
    let mlp = Mlp::new(&[3, 5, 2], &[Activation::Tanh, Activation::Identity]).unwrap();
    vjp_check::check(&Loads, &(), 4);
    vjp_check::check(&Loads, &(mlp.clone(),), 6);
    vjp_check::check(&Loads, &(Residual(mlp),), 7);
}

#[test]
fn the_library_components_left_to_this_file_match_dual_numbers() {
    vjp_check::check(&RlcCircuit, &(), 8);
    vjp_check::check(&GearDrive, &(), 9);
    vjp_check::check(&LaggedPush, &(), 10);
}
