//! The library's diodes and switch, built into circuits from library parts
//! only, against a hand-derived model, a closed form and the diode law
//! solved independently.

use modia_runtime::library::blocks::Step;
use modia_runtime::library::electrical::{
    Capacitor, ConstantVoltage, Diode, Ground, IdealDiode, IdealSwitch, Resistor, SineVoltage,
};
use modia_runtime::{Options, Simulation, Solver, model};

#[path = "common/event_times.rs"]
mod event_times;
#[path = "common/vjp_check.rs"]
mod vjp_check;

model! {
    /// A half-wave rectifier: a 10 V, 50 Hz sine, an ideal diode and a
    /// 1 mF capacitor with a 100 Ω load.
    model Rectifier {
        source: SineVoltage(V = 10.0, f = 50.0);
        D: IdealDiode(Ron = 0.1, Goff = 1e-9);
        C: Capacitor(C = 1e-3, v(init = 0.0));
        load: Resistor(R = 100.0);
        ground: Ground;
        connect(source.p, D.p);
        connect(D.n, C.p, load.p);
        connect(C.n, load.n, source.n, ground.p);
    }

    /// The same circuit derived by hand: the diode is `v_d / R_on` when
    /// `v_d > 0` and `G_off · v_d` otherwise.
    model RectifierOde {
        param V = 10.0, f = 50.0, R_on = 0.1, G_off = 1e-9, C = 1e-3, R = 100.0;
        var v_c(init = 0.0), v_d, i;
        equations {
            v_d = V * sin(6.283185307179586 * f * time) - v_c;
            i = if v_d > 0 { v_d / R_on } else { v_d * G_off };
            C * der(v_c) = i - v_c / R;
        }
    }

    /// 10 V charging 1 mF through 1 kΩ and a switch that a step closes at 0.5 s.
    model Charger {
        V: ConstantVoltage(V = 10.0);
        R: Resistor(R = 1000.0);
        S: IdealSwitch(Ron = 1e-5, Goff = 1e-5);
        C: Capacitor(C = 1e-3, v(init = 0.0));
        close: Step(height = 1.0, start_time = 0.5);
        ground: Ground;
        connect(V.p, R.p);
        connect(R.n, S.p);
        connect(S.n, C.p);
        connect(C.n, V.n, ground.p);
        connect(close.y, S.control);
    }

    /// A source through 100 Ω into an exponential diode, with a small
    /// capacitor across the diode that settles in microseconds.
    model DiodeBias {
        param U = 1.0;
        V: ConstantVoltage(V = U);
        R: Resistor(R = 100.0);
        D: Diode;
        C: Capacitor(C = 1e-6, v(init = 0.0));
        ground: Ground;
        connect(V.p, R.p);
        connect(R.n, D.p, C.p);
        connect(D.n, C.n, V.n, ground.p);
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

/// The ideal diode switches where the hand-derived diode does, and the
/// capacitor voltage agrees along five periods, with Tsit5 and Rodas4.
#[test]
fn the_ideal_diode_rectifies_as_the_hand_derived_circuit() {
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let opts = tight().solver(solver).saveat_every(0.001);
        let lib = Simulation::new(Rectifier)
            .simulate(0.0, 0.1, &opts)
            .unwrap();
        let ode = Simulation::new(RectifierOde)
            .simulate(0.0, 0.1, &opts)
            .unwrap();
        let (a, b) = (&lib["C.v"], &ode["v_c"]);
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!(
                (x - y).abs() < 1e-7 * (1.0 + y.abs()),
                "{solver:?}: {x} vs {y}"
            );
        }
        // The diode turns on and off near each crest: 9 switches after the start.
        event_times::assert_same_event_times(&lib, &ode, 9, 1e-9);
    }
}

/// Open, the switch leaks through Goff (time constant (R + 1/Goff)·C);
/// closed at 0.5 s, the capacitor charges with (R + Ron)·C: the piecewise
/// exponential to 1e-9.
#[test]
fn the_ideal_switch_closes_at_its_control_step() {
    let (v0, r, c, ron, goff) = (10.0f64, 1000.0, 1e-3, 1e-5, 1e-5);
    let tau_open = (r + 1.0 / goff) * c;
    let tau_closed = (r + ron) * c;
    let exact = |t: f64| {
        let at_close = v0 * (1.0 - (-0.5f64.min(t) / tau_open).exp());
        if t < 0.5 {
            at_close
        } else {
            v0 - (v0 - at_close) * (-(t - 0.5) / tau_closed).exp()
        }
    };
    let sol = Simulation::new(Charger)
        .simulate(0.0, 3.0, &tight().saveat_every(0.25))
        .unwrap();
    for (t, v) in sol.t().iter().zip(&sol["C.v"]) {
        assert!((v - exact(*t)).abs() < 1e-9, "at {t}: {v} vs {}", exact(*t));
    }
    assert!(sol.events().iter().any(|e| (e.t - 0.5).abs() < 1e-12));
}

/// The diode law, solved for the diode voltage by bisection: the current
/// through the resistor equals the diode's.
fn bias_point(u: f64) -> f64 {
    let (ids, vt, maxexp, rp, r) = (1e-6f64, 0.04, 15.0, 1e8, 100.0);
    let diode = |v: f64| {
        let x = v / vt;
        let e = if x > maxexp {
            maxexp.exp() * (1.0 + x - maxexp) - 1.0
        } else {
            x.exp() - 1.0
        };
        ids * e + v / rp
    };
    let (mut lo, mut hi) = (0.0, u);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (u - mid) / r > diode(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// At 1 V the diode works on its exponential, at 1 kV on the tangent
/// past `Maxexp`: the settled voltage is the bias point either way. (Stiff
/// once the diode conducts, with a time constant of microseconds: Rodas4.)
#[test]
fn the_exponential_diode_settles_at_its_bias_point() {
    for u in [1.0, 1000.0] {
        let exact = bias_point(u);
        let mut sim = Simulation::new(DiodeBias);
        sim.set("U", u).unwrap();
        let sol = sim
            .simulate(0.0, 0.01, &tight().solver(Solver::Rodas4))
            .unwrap();
        let v = *sol["D.v"].last().unwrap();
        assert!((v - exact).abs() < 1e-9 * exact, "U = {u}: {v} vs {exact}");
        let i = *sol["D.i"].last().unwrap();
        assert!((i - (u - v) / 100.0).abs() < 1e-9 * i, "U = {u}: {i}");
    }
    assert!(bias_point(1000.0) / 0.04 > 15.0 && bias_point(1.0) / 0.04 < 15.0);
}

/// The generated reverse-mode code of every circuit equals dual numbers
/// (in both modes of each switching part, wherever the check's random
/// states put them).
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Rectifier, &(), 1);
    vjp_check::check(&RectifierOde, &(), 2);
    vjp_check::check(&Charger, &(), 3);
    vjp_check::check(&DiodeBias, &(), 4);
}
