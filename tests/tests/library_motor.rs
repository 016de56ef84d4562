//! A DC motor with a gear and a load, its speed held by a PI controller
//! whose output a limiter clips, and by a PID with output limits and
//! anti-windup, built from library parts only, against the ODEs derived
//! by hand.

use modia_runtime::library::blocks::{Constant, Feedback, Limiter, PI, PID};
use modia_runtime::library::electrical::{EMF, Ground, Inductor, Resistor, SignalVoltage};
use modia_runtime::library::rotational::{IdealGear, Inertia, SpeedSensor};
use modia_runtime::{Model, Options, Simulation, Solver, model};

#[path = "common/event_times.rs"]
mod event_times;
#[path = "common/vjp_check.rs"]
mod vjp_check;

model! {
    /// The plant both drives control: a DC motor (driven by the signal
    /// `source.v`) geared to a load whose speed `speed.w` is measured.
    partial model Plant {
        source: SignalVoltage;
        R: Resistor(R = 1.0);
        L: Inductor(L = 0.01, i(init = 0.0));
        emf: EMF(k = 0.5);
        ground: Ground;
        motor: Inertia(J = 0.01, phi(init = 0.0), w(init = 0.0));
        gear: IdealGear(ratio = 10.0);
        load: Inertia(J = 0.5);
        speed: SpeedSensor;
        connect(source.p, R.p);
        connect(R.n, L.p);
        connect(L.n, emf.p);
        connect(emf.n, source.n, ground.p);
        connect(emf.flange, motor.flange_a);
        connect(motor.flange_b, gear.flange_a);
        connect(gear.flange_b, load.flange_a);
        connect(load.flange_b, speed.flange);
    }

    /// The drive: 2 rad/s asked of the load from rest (the motor needs 10 V
    /// of the 12 V the clip allows).
    model Drive {
        extends Plant;
        reference: Constant(k = 2.0);
        error: Feedback;
        controller: PI(k = 20.0, T = 0.1, x(init = 0.0));
        clip: Limiter(uMax = 12.0, uMin = -12.0);
        connect(reference.y, error.u1);
        connect(speed.w, error.u2);
        connect(error.y, controller.u);
        connect(controller.y, clip.u);
        connect(clip.y, source.v);
    }

    /// By hand: the load seen at the motor shaft adds `J2 / n²`; the
    /// voltage is the clipped PI output of the load-speed error.
    model DriveOde {
        param R = 1.0, L = 0.01, k = 0.5, J1 = 0.01, J2 = 0.5, n = 10.0;
        param kp = 20.0, T = 0.1, umax = 12.0, w_ref = 2.0;
        var i(init = 0.0), w1(init = 0.0), x(init = 0.0), e, u;
        equations {
            e = w_ref - w1 / n;
            der(x) = e;
            u = max(min(kp * (e + x / T), umax), -umax);
            L * der(i) = u - R * i - k * w1;
            (J1 + J2 / (n * n)) * der(w1) = k * i;
        }
    }

    /// The same drive held by a PID (Modelica's `LimPID`) whose output is
    /// limited to ±12 V, with anti-windup.
    model DrivePid {
        extends Plant;
        reference: Constant(k = 2.0);
        controller: PID(k = 20.0, Ti = 0.1, Td = 0.02, Nd = 10.0, Ni = 0.9,
            yMax = 12.0, yMin = -12.0, x_i(init = 0.0), x_d(init = 0.0));
        connect(reference.y, controller.u_s);
        connect(speed.w, controller.u_m);
        connect(controller.y, source.v);
    }

    /// By hand: the PID's integral bleeds by `(u - v) / (k Ni)` while the
    /// output `u` is limited; its derivative is filtered by `Td / Nd`.
    model DrivePidOde {
        param R = 1.0, L = 0.01, k = 0.5, J1 = 0.01, J2 = 0.5, n = 10.0;
        param kp = 20.0, Ti = 0.1, Td = 0.02, Nd = 10.0, Ni = 0.9, umax = 12.0, w_ref = 2.0;
        var i(init = 0.0), w1(init = 0.0), xi(init = 0.0), xd(init = 0.0), w, v, u;
        equations {
            w = w1 / n;
            v = kp * (w_ref - w + xi + Nd * (-w - xd));
            u = max(min(v, umax), -umax);
            Ti * der(xi) = w_ref - w + (u - v) / (kp * Ni);
            Td / Nd * der(xd) = -w - xd;
            L * der(i) = u - R * i - k * w1;
            (J1 + J2 / (n * n)) * der(w1) = k * i;
        }
    }
}

/// Runs `lib` (library parts) and `ode` (by hand) with Tsit5 and Rodas4
/// and checks that the load speed, the current and the switching times of
/// the limit agree to 1e-8; the limit `limited` is active at the start
/// and releases; the controller removes the error (2 rad/s at the end).
fn same_drive<A: Model + Copy + Send + Sync + 'static, B: Model + Copy + Send + Sync + 'static>(
    lib: A,
    ode: B,
    limited: &str,
) {
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let opts = Options::default()
            .rtol(1e-10)
            .atol(1e-12)
            .solver(solver)
            .saveat_every(0.05);
        let lib = Simulation::new(lib).simulate(0.0, 2.0, &opts).unwrap();
        let ode = Simulation::new(ode).simulate(0.0, 2.0, &opts).unwrap();
        for ((w, i), (w1, i1)) in
            (lib["speed.w.s"].iter().zip(&lib["L.i"])).zip(ode["w1"].iter().zip(&ode["i"]))
        {
            assert!(
                (w - w1 / 10.0).abs() < 1e-8 * (1.0 + w.abs()),
                "{solver:?}: {w} vs {}",
                w1 / 10.0
            );
            assert!(
                (i - i1).abs() < 1e-8 * (1.0 + i.abs()),
                "{solver:?}: {i} vs {i1}"
            );
        }
        // The limit releases at least once, where the hand-derived one does.
        event_times::assert_same_event_times(&lib, &ode, 1, 1e-9);
        assert_eq!(lib[limited][0], 12.0);
        let last = lib["speed.w.s"].last().unwrap();
        assert!((last - 2.0).abs() < 1e-3, "{solver:?}: {last}");
    }
}

/// The PI drive with its clip.
#[test]
fn the_library_drive_is_the_hand_derived_ode() {
    same_drive(Drive, DriveOde, "clip.y.s");
}

/// The PID drive with its output limits and anti-windup.
#[test]
fn the_library_pid_drive_is_the_hand_derived_ode() {
    same_drive(DrivePid, DrivePidOde, "controller.y.s");
}

/// The generated reverse-mode code of both models equals dual numbers.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Drive, &(), 1);
    vjp_check::check(&DriveOde, &(), 2);
    vjp_check::check(&DrivePid, &(), 3);
    vjp_check::check(&DrivePidOde, &(), 4);
}
