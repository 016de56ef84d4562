//! Sources, sensors and passive parts of every library domain, each in a
//! circuit of library parts against its closed-form solution.

use modia_runtime::library::blocks::{
    Add, CombiTimeTable, Constant, Derivative, FirstOrder, Gain, Integrator, PID, Product, Ramp,
    SecondOrder, Sine, Step,
};
use modia_runtime::library::electrical::{
    Capacitor, Conductor, ConstantCurrent, CurrentSensor, Ground, PowerSensor, Resistor,
    SignalCurrent, SignalVoltage, StepVoltage, VoltageSensor,
};
use modia_runtime::library::heat::{
    Convection, FixedHeatFlow, HeatCapacitor, PrescribedHeatFlow, PrescribedTemperature,
    TemperatureSensor,
};
use modia_runtime::library::{rotational, translational};
use modia_runtime::{Model, Options, Simulation, Solution, model};

#[path = "common/vjp_check.rs"]
mod vjp_check;

model! {
    /// A 5 V step at 0.2 s charging 1 mF through 0.01 S, with the
    /// capacitor's voltage, the current and the source's power measured.
    model StepRc {
        source: StepVoltage(V = 5.0, startTime = 0.2);
        ammeter: CurrentSensor;
        G: Conductor(G = 0.01);
        C: Capacitor(C = 1e-3, v(init = 0.0));
        voltmeter: VoltageSensor;
        wattmeter: PowerSensor;
        ground: Ground;
        connect(source.p, wattmeter.pc, wattmeter.pv);
        connect(wattmeter.nc, ammeter.p);
        connect(ammeter.n, G.p);
        connect(G.n, C.p, voltmeter.p);
        connect(C.n, voltmeter.n, source.n, wattmeter.nv, ground.p);
    }

    /// A ramp of current (0 to 2 A from 0.5 s to 1.5 s) into 0.5 F.
    model RampCharge {
        ramp: Ramp(height = 2.0, duration = 1.0, start_time = 0.5);
        source: SignalCurrent;
        C: Capacitor(C = 0.5, v(init = 0.0));
        ground: Ground;
        connect(ramp.y, source.i);
        connect(source.n, C.p);
        connect(source.p, C.n, ground.p);
    }

    /// A constant torque on an inertia held by a spring-damper, with the
    /// angle and the torque at the housing measured.
    model Twist {
        drive: rotational::ConstantTorque(tau_constant = 2.0);
        J: rotational::Inertia(J = 1.0, phi(init = 0.0), w(init = 0.0));
        sd: rotational::SpringDamper(c = 4.0, d = 0.4);
        torque: rotational::TorqueSensor;
        angle: rotational::AngleSensor;
        fixed: rotational::Fixed;
        connect(drive.flange, J.flange_b, angle.flange);
        connect(J.flange_a, sd.flange_b);
        connect(sd.flange_a, torque.flange_b);
        connect(torque.flange_a, fixed.flange);
    }

    /// A constant force on a mass held by a spring-damper, with position and
    /// speed measured.
    model Push {
        level: Constant(k = 3.0);
        force: translational::Force;
        mass: translational::Mass(m = 2.0, s(init = 0.0), v(init = 0.0));
        sd: translational::SpringDamper(c = 8.0, d = 1.6);
        fixed: translational::Fixed;
        position: translational::PositionSensor;
        speed: translational::SpeedSensor;
        connect(level.y, force.f);
        connect(force.flange, mass.flange_b, position.flange, speed.flange);
        connect(mass.flange_a, sd.flange_b);
        connect(sd.flange_a, fixed.flange);
    }

    /// A body at 300 K in a 350 K fluid (2 W/K), heated by 10 W fixed and
    /// 2 · 5 W prescribed: it settles at 360 K.
    model Heating {
        body: HeatCapacitor(C = 10.0, T(init = 300.0));
        convection: Convection;
        coefficient: Constant(k = 2.0);
        fluid: PrescribedTemperature;
        ambient: Constant(k = 350.0);
        heater: FixedHeatFlow(Q_flow = 10.0);
        pump: PrescribedHeatFlow;
        power: Product;
        a: Constant(k = 2.0);
        b: Constant(k = 5.0);
        thermometer: TemperatureSensor;
        connect(body.port, convection.solid, heater.port, pump.port, thermometer.port);
        connect(convection.fluid, fluid.port);
        connect(coefficient.y, convection.Gc);
        connect(ambient.y, fluid.T);
        connect(a.y, power.u1);
        connect(b.y, power.u2);
        connect(power.y, pump.Q_flow);
    }
}

model! {
    /// A unit ramp into a filtered derivative (k = 2, T = 0.1) and a unit
    /// step into a second-order system (k = 3, w = 4, D = 0.25).
    model Filters {
        ramp: Ramp(height = 10.0, duration = 10.0);
        derivative: Derivative(k = 2.0, T = 0.1, x(init = 0.0));
        step: Constant(k = 1.0);
        second: SecondOrder(k = 3.0, w = 4.0, D = 0.25, y_(init = 0.0), yd(init = 0.0));
        connect(ramp.y, derivative.u);
        connect(step.y, second.u);
    }

    /// A PID held at an error of 1 (set point 1, measurement 0) until its
    /// output reaches the limit 4 at 0.5 s; then the anti-windup holds the
    /// integral at a finite value.
    model Windup {
        set: Constant(k = 1.0);
        measured: Constant(k = 0.0);
        pid: PID(k = 2.0, Ti = 0.5, Td = 0.1, yMax = 4.0, yMin = -4.0, x_i(init = 0.0), x_d(init = 0.0));
        connect(set.y, pid.u_s);
        connect(measured.y, pid.u_m);
    }

    /// A PID on a ramping set point (slope 0.1) with the derivative acting
    /// on it (wd = 1), far from its limits.
    model Tracking {
        set: Ramp(height = 1.0, duration = 10.0);
        measured: Constant(k = 0.0);
        pid: PID(k = 2.0, Ti = 0.5, Td = 0.2, Nd = 4.0, wd = 1.0, yMax = 100.0, yMin = -100.0, x_i(init = 0.0), x_d(init = 0.0));
        connect(set.y, pid.u_s);
        connect(measured.y, pid.u_m);
    }
}

model! {
    /// A flywheel at 2 rad/s braked by friction (τc = 1, τs = 1.5): it
    /// stops at 2 s and stays.
    model Coasting {
        J: rotational::Inertia(J = 1.0, phi(init = 0.0), w(init = 2.0));
        bearing: rotational::Friction(tau_c = 1.0, tau_s = 1.5);
        connect(J.flange_b, bearing.flange_a);
    }

    /// A flywheel at rest under a torque ramp 0.5·t: stuck until the
    /// torque passes τs = 1.5 at 3 s, then sliding against τc = 1.
    model BreakAway {
        ramp: Ramp(height = 5.0, duration = 10.0);
        drive: rotational::Torque;
        J: rotational::Inertia(J = 1.0, phi(init = 0.0), w(init = 0.0));
        bearing: rotational::Friction(tau_c = 1.0, tau_s = 1.5);
        connect(ramp.y, drive.tau);
        connect(drive.flange, J.flange_a);
        connect(J.flange_b, bearing.flange_a);
    }
}

model! {
    /// A mass pushed by 1 N from rest at 0 into the stop at 0.5 (hit at
    /// 1 s), held there until the force turns to −1 N at 3 s, then pushed
    /// across into the stop at −0.5 (hit at 3 + √2 s), held there.
    model Slider {
        push: Step(offset = 1.0, height = -2.0, start_time = 3.0);
        force: translational::Force;
        mass: translational::Stop(m = 1.0, smax = 0.5, smin = -0.5, s(init = 0.0), v(init = 0.0));
        connect(push.y, force.f);
        connect(force.flange, mass.flange_a);
    }
}

fn solve<M: modia_runtime::Model + Clone + Send + Sync + 'static>(model: M, t1: f64) -> Solution {
    let opts = Options::default()
        .rtol(1e-10)
        .atol(1e-12)
        .saveat_every(0.05);
    Simulation::new(model).simulate(0.0, t1, &opts).unwrap()
}

/// Checks `sol[name]` against `exact(t)` to `tol` at the save points `t`
/// that `keep` accepts.
fn check_where(
    sol: &Solution,
    name: &str,
    exact: impl Fn(f64) -> f64,
    tol: f64,
    keep: impl Fn(f64) -> bool,
) {
    for (t, v) in sol.t().iter().zip(&sol[name]).filter(|(t, _)| keep(**t)) {
        let e = exact(*t);
        assert!(
            (v - e).abs() <= tol * (1.0 + e.abs()),
            "{name} at {t}: {v} vs {e}"
        );
    }
}

/// Checks `sol[name]` against `exact(t)` at every save point to `tol`.
fn check(sol: &Solution, name: &str, exact: impl Fn(f64) -> f64, tol: f64) {
    check_where(sol, name, exact, tol, |_| true);
}

/// As [`check`], for a variable that jumps at events: save points at an
/// event's time (which may hold the value before or after it) are skipped.
fn check_between_events(sol: &Solution, name: &str, exact: impl Fn(f64) -> f64, tol: f64) {
    let away = |t: f64| sol.events().iter().all(|e| (e.t - t).abs() >= 1e-9);
    check_where(sol, name, exact, tol, away);
}

#[test]
fn step_voltage_conductor_and_the_three_sensors() {
    let sol = solve(StepRc, 1.0);
    let decay = |t: f64| {
        if t < 0.2 {
            0.0
        } else {
            (-(t - 0.2) / 0.1).exp()
        }
    };
    let on = |t: f64| if t < 0.2 { 0.0 } else { 1.0 };
    check(
        &sol,
        "voltmeter.v.s",
        |t| 5.0 * on(t) * (1.0 - decay(t)),
        1e-8,
    );
    check(&sol, "ammeter.i.s", |t| 0.05 * decay(t), 1e-8);
    check(&sol, "wattmeter.power.s", |t| 0.25 * decay(t), 1e-8);
}

#[test]
fn a_ramp_of_current_charges_a_capacitor_quadratically() {
    let sol = solve(RampCharge, 2.0);
    let v = |t: f64| match t {
        t if t < 0.5 => 0.0,
        t if t < 1.5 => 2.0 * (t - 0.5) * (t - 0.5),
        t => 2.0 + 4.0 * (t - 1.5),
    };
    check(&sol, "C.v", v, 1e-9);
}

/// `x'' + 2δ x' + ω₀² x = a` from rest: the step response and its rate.
fn step_response(delta: f64, w0: f64, a: f64) -> (impl Fn(f64) -> f64, impl Fn(f64) -> f64) {
    let w = (w0 * w0 - delta * delta).sqrt();
    let level = a / (w0 * w0);
    let x = move |t: f64| {
        level * (1.0 - (-delta * t).exp() * ((w * t).cos() + delta / w * (w * t).sin()))
    };
    let v = move |t: f64| level * (-delta * t).exp() * (w + delta * delta / w) * (w * t).sin();
    (x, v)
}

#[test]
fn constant_torque_spring_damper_and_the_rotational_sensors() {
    let sol = solve(Twist, 3.0);
    let (phi, w) = step_response(0.2, 2.0, 2.0);
    check(&sol, "angle.phi.s", &phi, 1e-8);
    // The sensor at the housing takes the spring-damper's torque back.
    check(&sol, "torque.tau.s", |t| -(4.0 * phi(t) + 0.4 * w(t)), 1e-8);
}

#[test]
fn force_spring_damper_and_the_translational_sensors() {
    let sol = solve(Push, 3.0);
    let (s, v) = step_response(0.4, 2.0, 1.5);
    check(&sol, "position.s.s", &s, 1e-8);
    check(&sol, "speed.v.s", &v, 1e-8);
}

#[test]
fn convection_and_heat_flows_settle_the_body_at_its_balance() {
    let sol = solve(Heating, 10.0);
    check(
        &sol,
        "thermometer.T.s",
        |t| 360.0 - 60.0 * (-0.2 * t).exp(),
        1e-10,
    );
}

#[test]
fn the_filtered_derivative_and_the_second_order_system() {
    let sol = solve(Filters, 3.0);
    // x' = (t - x)/T: x = t - T (1 - e^{-t/T}), y = k (1 - e^{-t/T}).
    check(
        &sol,
        "derivative.y.s",
        |t| 2.0 * (1.0 - (-t / 0.1).exp()),
        1e-8,
    );
    let (y, _) = step_response(0.25 * 4.0, 4.0, 3.0 * 16.0);
    check(&sol, "second.y.s", &y, 1e-8);
}

/// Unlimited, `v = k (1 + t / Ti)` reaches 4 at 0.5 s; limited, the
/// integral follows `x' = (1 + (4 − v) / (k Ni)) / Ti`, linear, to its
/// balance `Ni + yMax/k − 1 = 1.9`.
#[test]
fn the_pid_output_limit_and_its_anti_windup() {
    let sol = solve(Windup, 3.0);
    let b = 1.0 / (0.9 * 0.5);
    let x_i = |t: f64| {
        if t < 0.5 {
            t / 0.5
        } else {
            1.9 - 0.9 * (-b * (t - 0.5)).exp()
        }
    };
    check(&sol, "pid.x_i", x_i, 1e-8);
    check(&sol, "pid.y.s", |t| (2.0 * (1.0 + x_i(t))).min(4.0), 1e-8);
    assert!(sol.events().iter().any(|e| (e.t - 0.5).abs() < 1e-10));
}

/// On a set point `0.1 t` with `wd = 1`: the integral is `0.1 t² / (2 Ti)`
/// and the derivative part `Td · 0.1 (1 − e^{−t Nd / Td})`.
#[test]
fn the_pid_derivative_acts_on_the_set_point() {
    let sol = solve(Tracking, 3.0);
    let v = |t: f64| {
        let (p, i) = (0.1 * t, 0.1 * t * t / (2.0 * 0.5));
        let d = 0.2 * 0.1 * (1.0 - (-t * 4.0 / 0.2).exp());
        2.0 * (p + i + d)
    };
    check(&sol, "pid.y.s", v, 1e-8);
}

/// Sliding, `w = 2 − t`; stuck from 2 s on, held by no torque at all.
#[test]
fn friction_brakes_a_flywheel_to_rest_and_holds_it() {
    let sol = solve(Coasting, 4.0);
    check(&sol, "J.w", |t| (2.0 - t).max(0.0), 1e-9);
    check(
        &sol,
        "J.phi",
        |t| if t < 2.0 { 2.0 * t - t * t / 2.0 } else { 2.0 },
        1e-9,
    );
    check_between_events(
        &sol,
        "bearing.mode",
        |t| if t < 2.0 { 1.0 } else { 0.0 },
        0.0,
    );
    let stop = sol.events().iter().find(|e| e.t > 0.0).unwrap();
    assert!((stop.t - 2.0).abs() < 1e-10, "{}", stop.t);
}

/// Stuck while `0.5 t ≤ 1.5` (the bearing holds the ramp's torque), then
/// `w = ∫₃ᵗ (0.5 s − 1) ds`.
#[test]
fn friction_holds_until_the_torque_breaks_it_away() {
    let sol = solve(BreakAway, 5.0);
    let w = |t: f64| {
        if t < 3.0 {
            0.0
        } else {
            0.25 * (t * t - 9.0) - (t - 3.0)
        }
    };
    check(&sol, "J.w", w, 1e-9);
    check_between_events(
        &sol,
        "bearing.tau",
        |t| if t < 3.0 { 0.5 * t } else { 1.0 },
        1e-9,
    );
    let start = sol.events().iter().find(|e| e.t > 0.0).unwrap();
    assert!((start.t - 3.0).abs() < 1e-10, "{}", start.t);
}

#[test]
fn a_mass_between_stops_hits_rests_and_leaves_on_time() {
    let sol = solve(Slider, 6.0);
    let hit = 3.0 + 2.0f64.sqrt();
    let s = |t: f64| match t {
        t if t < 1.0 => t * t / 2.0,
        t if t < 3.0 => 0.5,
        t if t < hit => 0.5 - (t - 3.0) * (t - 3.0) / 2.0,
        _ => -0.5,
    };
    let v = |t: f64| match t {
        t if t < 1.0 => t,
        t if t < 3.0 => 0.0,
        t if t < hit => -(t - 3.0),
        _ => 0.0,
    };
    check(&sol, "mass.s", s, 1e-9);
    check_between_events(&sol, "mass.v", v, 1e-9);
    // The clause fires three times (a relation that only switches, as
    // `s > smax` when the mass leaves the stop it rested on, is an event too).
    let times: Vec<f64> = (sol.events().iter())
        .filter(|e| !e.fired.is_empty())
        .map(|e| e.t)
        .collect();
    assert_eq!(times.len(), 3, "{times:?}");
    for (t, e) in times.iter().zip([1.0, 3.0, hit]) {
        assert!((t - e).abs() < 1e-9, "{times:?}");
    }
}

#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Slider, &(), 11);
    vjp_check::check(&Coasting, &(), 9);
    vjp_check::check(&BreakAway, &(), 10);
    vjp_check::check(&Filters, &(), 6);
    vjp_check::check(&Windup, &(), 7);
    vjp_check::check(&Tracking, &(), 8);
    vjp_check::check(&StepRc, &(), 1);
    vjp_check::check(&RampCharge, &(), 2);
    vjp_check::check(&Twist, &(), 3);
    vjp_check::check(&Push, &(), 4);
    vjp_check::check(&Heating, &(), 5);
    vjp_check::check(&TableRc, &(), 12);
    vjp_check::check(&HeldTable, &(), 13);
    vjp_check::check(&SignalChain, &(), 14);
}

model! {
    /// A delayed sine through a gain into a weighted sum with a constant,
    /// the constant into a first-order lag, and a constant current into
    /// a capacitor.
    model SignalChain {
        sine: Sine(amplitude = 2.0, f = 0.5, phase = 0.3, offset = 1.0, start_time = 0.5);
        gain: Gain(k = 3.0);
        c: Constant(k = 0.25);
        add: Add(k1 = 2.0, k2 = -1.0);
        lag: FirstOrder(k = 1.5, T = 0.4, x(init = 0.0));
        I: ConstantCurrent(I = 0.5);
        C: Capacitor(C = 0.25, v(init = 0.0));
        ground: Ground;
        connect(sine.y, gain.u);
        connect(gain.y, add.u1);
        connect(c.y, add.u2, lag.u);
        connect(I.n, C.p);
        connect(C.n, I.p, ground.p);
    }
}

#[test]
fn signal_blocks_and_a_current_source_follow_their_formulas() {
    let sol = Simulation::new(SignalChain)
        .simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    let pi = std::f64::consts::PI;
    for t in [0.25, 0.5, 1.0, 1.7, 2.0] {
        let sine = 1.0
            + if t < 0.5 {
                0.0
            } else {
                2.0 * (pi * (t - 0.5) + 0.3).sin()
            };
        let add = 2.0 * 3.0 * sine - 0.25;
        assert!(
            (sol.at("add.y.s", t).unwrap() - add).abs() < 1e-12,
            "add at {t}"
        );
        let lag = 1.5 * 0.25 * (1.0 - (-t / 0.4).exp());
        assert!(
            (sol.at("lag.y.s", t).unwrap() - lag).abs() < 1e-9,
            "lag at {t}"
        );
        assert!(
            (sol.at("C.v", t).unwrap() - 0.5 * t / 0.25).abs() < 1e-9,
            "C.v at {t}"
        );
    }
}

model! {
    /// A two-column table: the first drives an RC lag (τ = 0.5 s), the
    /// second is read as it is. Linear segments, continued linearly
    /// after the last row (the default).
    model TableRc {
        tab: CombiTimeTable(table = [[0.0, 0.0, 1.0], [1.0, 2.0, 1.0], [2.0, 2.0, 0.0], [4.0, -1.0, 0.0]]);
        source: SignalVoltage;
        R: Resistor(R = 1.0);
        C: Capacitor(C = 0.5, v(init = 0.0));
        ground: Ground;
        connect(tab.y[1], source.v);
        connect(source.p, R.p);
        connect(R.n, C.p);
        connect(C.n, source.n, ground.p);
    }

    /// A table read from `tests/data/table.csv` (with a jump at 1), held
    /// constant per segment and beyond its ends, shifted, stretched and
    /// offset; its integral is exact.
    model HeldTable {
        tab: CombiTimeTable(table = csv("data/table.csv"), smoothness = 3, extrapolation = 1,
            offset = 0.5, shiftTime = 1.0, timeScale = 2.0);
        area: Integrator(x(init = 0.0));
        connect(tab.y[1], area.u);
    }
}

/// The RC lag's voltage driven by the piecewise-linear `u`, segment by
/// segment: on `u = a + b s` from `v0`,
/// `v = a + b s - b τ + (v0 - a + b τ) e^(-s/τ)`.
fn rc_of_segments(segments: &[(f64, f64, f64, f64)], tau: f64) -> f64 {
    let mut v = 0.0;
    for &(t0, t1, a, b) in segments {
        let s = t1 - t0;
        v = a + b * s - b * tau + (v - a + b * tau) * (-s / tau).exp();
    }
    v
}

#[test]
fn a_table_drives_an_rc_lag_as_its_piecewise_solution_says() {
    let sol = Simulation::new(TableRc)
        .simulate(0.0, 5.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    // Segments (start, end, u at start, slope); after t = 4 the last
    // segment's slope -1.5 continues.
    let exact = rc_of_segments(
        &[
            (0.0, 1.0, 0.0, 2.0),
            (1.0, 2.0, 2.0, 0.0),
            (2.0, 4.0, 2.0, -1.5),
            (4.0, 5.0, -1.0, -1.5),
        ],
        0.5,
    );
    assert!(
        (sol.at("C.v", 5.0).unwrap() - exact).abs() < 1e-8,
        "{} vs {exact}",
        sol.at("C.v", 5.0).unwrap()
    );
    for (t, y1, y2) in [
        (0.5, 1.0, 1.0),
        (1.5, 2.0, 0.5),
        (3.0, 0.5, 0.0),
        (5.0, -2.5, 0.0),
    ] {
        assert!(
            (sol.at("tab.y[1].s", t).unwrap() - y1).abs() < 1e-12,
            "y[1] at {t}"
        );
        assert!(
            (sol.at("tab.y[2].s", t).unwrap() - y2).abs() < 1e-12,
            "y[2] at {t}"
        );
    }
    // Every breakpoint is a time event.
    let events = TableRc.time_events(sol.parameters());
    for t in [0.0, 1.0, 2.0, 4.0] {
        assert!(events.contains(&t), "{t} not in {events:?}");
    }
}

#[test]
fn a_table_from_a_file_held_per_segment_and_beyond_its_ends() {
    let sol = Simulation::new(HeldTable)
        .simulate(0.0, 10.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    // τ = (t - 1) / 2: rows at τ = 0, 1, 1, 3 are t = 1, 3, 3, 7. Held:
    // 1 before t = 3 (also before t = 1), then -2 (the later of the two
    // rows at τ = 1) until t = 7, then 0.5; plus the offset 0.5.
    let level = |t: f64| {
        0.5 + if t < 3.0 {
            1.0
        } else if t < 7.0 {
            -2.0
        } else {
            0.5
        }
    };
    for t in [0.5, 2.0, 3.5, 6.9, 7.0, 9.0] {
        assert!(
            (sol.at("tab.y[1].s", t).unwrap() - level(t)).abs() < 1e-12,
            "at {t}"
        );
    }
    let area = 3.0 * 1.5 + 4.0 * -1.5 + 3.0 * 1.0;
    assert!((sol.at("area.x", 10.0).unwrap() - area).abs() < 1e-9);
}
