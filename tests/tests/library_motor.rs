//! A DC motor with a gear and a load, its speed held by a PI controller
//! whose output a limiter clips, built from library parts only, against
//! the ODE derived by hand.

use modia_runtime::library::blocks::{Constant, Feedback, Limiter, PI};
use modia_runtime::library::electrical::{EMF, Ground, Inductor, Resistor, SignalVoltage};
use modia_runtime::library::rotational::{IdealGear, Inertia, SpeedSensor};
use modia_runtime::{Options, Simulation, Solver, model};

#[path = "common/event_times.rs"]
mod event_times;
#[path = "common/vjp_check.rs"]
mod vjp_check;

model! {
    /// The drive: 2 rad/s asked of the load from rest (the motor needs 10 V
    /// of the 12 V the clip allows).
    model Drive {
        reference: Constant(k = 2.0);
        error: Feedback;
        controller: PI(k = 20.0, T = 0.1, x(init = 0.0));
        clip: Limiter(uMax = 12.0, uMin = -12.0);
        source: SignalVoltage;
        R: Resistor(R = 1.0);
        L: Inductor(L = 0.01, i(init = 0.0));
        emf: EMF(k = 0.5);
        ground: Ground;
        motor: Inertia(J = 0.01, phi(init = 0.0), w(init = 0.0));
        gear: IdealGear(ratio = 10.0);
        load: Inertia(J = 0.5);
        speed: SpeedSensor;
        connect(reference.y, error.u1);
        connect(speed.w, error.u2);
        connect(error.y, controller.u);
        connect(controller.y, clip.u);
        connect(clip.y, source.v);
        connect(source.p, R.p);
        connect(R.n, L.p);
        connect(L.n, emf.p);
        connect(emf.n, source.n, ground.p);
        connect(emf.flange, motor.flange_a);
        connect(motor.flange_b, gear.flange_a);
        connect(gear.flange_b, load.flange_a);
        connect(load.flange_b, speed.flange);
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
}

/// Speed, current and the limiter's switching times agree to 1e-8, with
/// Tsit5 and Rodas4; the clip is active at the start and releases.
#[test]
fn the_library_drive_is_the_hand_derived_ode() {
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let opts = Options::default()
            .rtol(1e-10)
            .atol(1e-12)
            .solver(solver)
            .saveat_every(0.05);
        let lib = Simulation::new(Drive).simulate(0.0, 2.0, &opts).unwrap();
        let ode = Simulation::new(DriveOde).simulate(0.0, 2.0, &opts).unwrap();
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
        // The clip releases at least once, where the hand-derived one does.
        event_times::assert_same_event_times(&lib, &ode, 1, 1e-9);
        assert_eq!(lib["clip.y.s"][0], 12.0);
        // The PI removes the error: the load turns at 2 rad/s.
        let last = lib["speed.w.s"].last().unwrap();
        assert!((last - 2.0).abs() < 1e-3, "{last}");
    }
}

/// The generated reverse-mode code of both models equals dual numbers.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Drive, &(), 1);
    vjp_check::check(&DriveOde, &(), 2);
}
