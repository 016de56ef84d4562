//! Physical models with events (issue 12), written in the modeling language
//! and checked against piecewise analytic solutions: a mass against a hard
//! stop, Coulomb friction, Chua's circuit, a sampled PI controller.

use modia_runtime::{
    CheckpointMse, Method, Model, Options, SimError, Simulation, Solver, Wrt, model,
};
use std::f64::consts::TAU;

model! {
    /// A mass on a spring (stiffness `k`, pushed by a constant force `F`)
    /// against a stiff stop at `s_max`: a penalty spring `c·(s − s_max)`
    /// beyond it.
    pub model Stop {
        param m = 1.0, k = 1.0, F = 0.2, c = 1.0e4, s_max = 0.5;
        var s(init = 0.0), v(init = 1.0);
        equations {
            der(s) = v;
            m * der(v) = F - k * s - (if s > s_max { c * (s - s_max) } else { 0.0 });
        }
    }

    /// Coulomb friction written with `sign(v)`.
    pub model Coulomb {
        param m = 1.0, F = 0.07, muN = 0.3;
        var s(init = 0.0), v(init = 0.6);
        equations {
            der(s) = v;
            m * der(v) = F - muN * sign(v);
        }
    }

    /// Stick-slip friction with a discrete mode: `+1` sliding forward, `0`
    /// stuck, `−1` sliding backward, under a force `Fc + F0·sin(w·time)`;
    /// kinetic friction `muN`, static `musN`. A slide ends where `v`
    /// crosses zero, a stuck phase where `|F|` exceeds the static friction;
    /// then the mass starts from rest, stuck if `|F| ≤ musN` and else
    /// sliding in the direction of `F` (one clause: a variable has one
    /// assignment).
    pub model StickSlip {
        param m = 1.0, muN = 0.3, musN = 0.5, Fc = 0.0, F0 = 0.8, w = 1.0, v0 = 0.05;
        discrete var mode(init = 1.0);
        var s(init = 0.0), v(init = v0), F;
        equations {
            F = Fc + F0 * sin(w * time);
            der(s) = v;
            m * der(v) = mode * mode * F - muN * mode;
            when (v < 0 && mode > 0.5) || (v > 0 && mode < -0.5)
                || ((F > musN || F < -musN) && mode > -0.5 && mode < 0.5) {
                reinit(v, 0.0);
                mode = noEvent(if abs(F) <= musN { 0.0 } else { sign(F) });
            }
        }
    }

    /// Chua's circuit (dimensionless, the double scroll) with its
    /// piecewise-linear diode `g(x) = m0·x + (m1 − m0)/2·(|x + 1| − |x − 1|)`.
    pub model Chua {
        param alpha = 15.6, beta = 28.0, m0 = -0.7142857142857143, m1 = -1.1428571428571428;
        var x(init = 0.7), y(init = 0.0), z(init = 0.0);
        equations {
            der(x) = alpha * (y - x - (m0 * x + 0.5 * (m1 - m0) * (abs(x + 1) - abs(x - 1))));
            der(y) = x - y + z;
            der(z) = -beta * y;
        }
    }

    /// Chua's circuit with a smooth (cubic) diode `g(x) = a·x³ + b·x`.
    pub model ChuaCubic {
        param alpha = 15.6, beta = 28.0, a = 0.0634920634920635, b = -1.1428571428571428;
        var x(init = 0.7), y(init = 0.0), z(init = 0.0);
        equations {
            der(x) = alpha * (y - x - (a * x * x * x + b * x));
            der(y) = x - y + z;
            der(z) = -beta * y;
        }
    }

    /// A first-order plant `T·y' = u − y` under a discrete PI controller
    /// sampled every `Ts`: at each tick the error `r − y` (the value before
    /// the tick: every read in a clause sees the values before the event)
    /// updates the integral and the held output `u`.
    pub model PiLoop {
        param T = 0.5, Ts = 0.1, Kp = 2.0, Ki = 1.5, r = 1.0;
        discrete var u(init = 0.0), integ(init = 0.0);
        var y(init = 0.0);
        equations {
            der(y) = (u - y) / T;
            when sample(Ts, Ts) {
                integ = pre(integ) + Ts * (r - y);
                u = Kp * (r - y) + Ki * (pre(integ) + Ts * (r - y));
            }
        }
    }
}

/// The three solvers at a tolerance (Rk4 at a step for which its error is
/// below it on these models).
fn solvers(rtol: f64, dt: f64) -> [Options; 3] {
    let tight = Options::default().rtol(rtol).atol(rtol * 1e-2);
    [
        tight.clone(),
        tight.solver(Solver::Rodas4),
        Options::default()
            .solver(Solver::Rk4 { dt })
            .max_steps(1_000_000),
    ]
}

/// Harmonic motion `s = center + a·cos(wτ) + (b/w)·sin(wτ)`, `τ = t − t0`:
/// one phase of the piecewise analytic solutions.
#[derive(Debug, Clone, Copy)]
struct Harmonic {
    t0: f64,
    center: f64,
    w: f64,
    a: f64,
    b: f64,
}

impl Harmonic {
    /// Position and velocity at `t`.
    fn at(&self, t: f64) -> (f64, f64) {
        let (sin, cos) = (self.w * (t - self.t0)).sin_cos();
        (
            self.center + self.a * cos + self.b / self.w * sin,
            -self.a * self.w * sin + self.b * cos,
        )
    }

    /// The first time after `t0` at which the position is `level`, which it
    /// is not at `t0` unless `from_level` (then the first return to it).
    /// With `R·cos(wτ − φ)` for the displacement: `wτ = φ ± acos(·)` mod 2π.
    fn reaches(&self, level: f64, from_level: bool) -> f64 {
        let phi = (self.b / self.w).atan2(self.a);
        let theta = if from_level {
            (2.0 * phi).rem_euclid(TAU)
        } else {
            let r = self.a.hypot(self.b / self.w);
            let q = ((level - self.center) / r).acos();
            (phi + q).rem_euclid(TAU).min((phi - q).rem_euclid(TAU))
        };
        self.t0 + theta / self.w
    }
}

/// The stop model's parameters and initial values, for the analytic
/// solution.
#[derive(Debug, Clone, Copy)]
struct StopCase {
    m: f64,
    k: f64,
    f: f64,
    c: f64,
    s_max: f64,
    s0: f64,
    v0: f64,
}

const STOP: StopCase = StopCase {
    m: 1.0,
    k: 1.0,
    f: 0.2,
    c: 1.0e4,
    s_max: 0.5,
    s0: 0.0,
    v0: 1.0,
};

impl StopCase {
    /// The piecewise analytic solution up to `t_end`: harmonic motions
    /// about `F/k` at `√(k/m)` off the stop and about `(F + c·s_max)/(k + c)`
    /// at `√((k + c)/m)` on it, glued at the crossings of `s = s_max`
    /// (which it returns: the phases and the crossing times).
    fn exact(&self, t_end: f64) -> (Vec<Harmonic>, Vec<f64>) {
        let free = (self.f / self.k, (self.k / self.m).sqrt());
        let pressed = (
            (self.f + self.c * self.s_max) / (self.k + self.c),
            ((self.k + self.c) / self.m).sqrt(),
        );
        let (mut t, mut s, mut v) = (0.0, self.s0, self.v0);
        let mut on_stop = s > self.s_max;
        let (mut phases, mut crossings) = (Vec::new(), Vec::new());
        loop {
            let (center, w) = if on_stop { pressed } else { free };
            let phase = Harmonic {
                t0: t,
                center,
                w,
                a: s - center,
                b: v,
            };
            phases.push(phase);
            t = phase.reaches(self.s_max, !crossings.is_empty());
            if t > t_end {
                return (phases, crossings);
            }
            crossings.push(t);
            (s, v) = (self.s_max, phase.at(t).1);
            on_stop = !on_stop;
        }
    }

    /// Position and velocity at `t` by [`StopCase::exact`].
    fn state(&self, t: f64) -> (f64, f64) {
        let (phases, _) = self.exact(t);
        phases.last().unwrap().at(t)
    }
}

/// The mass hits the stop three times in 10 s: with each solver at rtol
/// 1e-10 the crossings of `s = s_max` are the events, at the analytic
/// times to 1e-9, and position and velocity on a grid equal the piecewise
/// analytic solution to 1e-8 (amplitude and peak speed are about 1).
#[test]
fn a_mass_against_a_hard_stop_is_the_piecewise_analytic_motion() {
    let t_end = 10.0;
    let (_, crossings) = STOP.exact(t_end);
    assert_eq!(crossings.len(), 6);
    for opts in solvers(1e-10, 1e-4) {
        let sol = Simulation::new(Stop).simulate(0.0, t_end, &opts).unwrap();
        let events = sol.events();
        assert_eq!(events.len(), crossings.len(), "{:?}", opts);
        for (e, &t) in events.iter().zip(&crossings) {
            assert_eq!(e.switched, ["s > s_max"]);
            assert!((e.t - t).abs() < 1e-9, "{:?}: {} vs {t}", opts, e.t);
        }
        let (ds, dv) = motion_error(&sol, t_end, |t| STOP.state(t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e}, {dv:e}", opts);
    }
}

/// At rtol 1e-6 (Tsit5, the default atol) the error over 20 s (six hits)
/// is at the tolerance's level: the position's below 1e-5 of the amplitude
/// (about 1), the velocity's below 1e-5 of `ω·amplitude` with the stop's
/// `ω = √((k + c)/m) = 100/s` (on the stop the velocity turns at that rate,
/// so an error δ in time is one of `100·δ` in velocity). With `noEvent`
/// around the stop's `if` the same run is off by 1e-4 in position and
/// 9e-3 in velocity (the defect).
#[test]
fn a_hard_stop_at_a_loose_tolerance_is_as_accurate_as_asked() {
    let t_end = 20.0;
    let sol = Simulation::new(Stop)
        .simulate(0.0, t_end, &Options::default().rtol(1e-6))
        .unwrap();
    assert_eq!(sol.events().len(), STOP.exact(t_end).1.len());
    let (ds, dv) = motion_error(&sol, t_end, |t| STOP.state(t));
    let w = ((STOP.k + STOP.c) / STOP.m).sqrt();
    assert!(ds < 1e-5 && dv < 1e-5 * w, "{ds:e}, {dv:e}");
}

/// The largest errors of position `s` and velocity `v` of a solution
/// against the motion `exact(t) = (s, v)`, on a grid of 2001 points of
/// `[0, t_end]` (the dense output between the steps).
fn motion_error(
    sol: &modia_runtime::Solution,
    t_end: f64,
    exact: impl Fn(f64) -> (f64, f64),
) -> (f64, f64) {
    let (mut ds, mut dv) = (0.0f64, 0.0f64);
    for i in 0..=2000 {
        let t = t_end * i as f64 / 2000.0;
        let (s, v) = exact(t);
        ds = ds.max((sol.at("s", t).unwrap() - s).abs());
        dv = dv.max((sol.at("v", t).unwrap() - v).abs());
    }
    (ds, dv)
}

/// `m·v' = F − μN·sign(v)` with `|F| < μN` from `v0 > 0`: the mass slows
/// down linearly and stops at `t* = m·v0/(μN − F)`; up to there the motion
/// is the parabola (to 1e-10), and beyond it `sign(v)` would switch back
/// and forth at `v = 0` forever, so the solve ends in a chattering error
/// naming the relation, at `t*` to 1e-6, with each solver.
#[test]
fn sign_friction_past_the_stop_is_a_chattering_error() {
    let (m, f, mu_n, v0) = (1.0, 0.07, 0.3, 0.6);
    let a = (f - mu_n) / m;
    let t_star = -v0 / a;
    for opts in solvers(1e-8, 1e-2) {
        let sol = Simulation::new(Coulomb)
            .simulate(0.0, 0.99 * t_star, &opts)
            .unwrap();
        let t = sol.final_time();
        assert!((sol["v"].last().unwrap() - (v0 + a * t)).abs() < 1e-10);
        let s = v0 * t + 0.5 * a * t * t;
        assert!((sol["s"].last().unwrap() - s).abs() < 1e-10);
        match Simulation::new(Coulomb).simulate(0.0, 2.0 * t_star, &opts) {
            Err(SimError::Chattering { t, relation, .. }) => {
                assert_eq!(relation, "v > 0", "{:?}", opts);
                assert!((t - t_star).abs() < 1e-6, "{t} vs {t_star}");
            }
            other => panic!("{:?}: {other:?}", opts),
        }
    }
}

/// The stick-slip model's parameters and initial values.
#[derive(Debug, Clone, Copy)]
struct StickSlipCase {
    m: f64,
    mu_n: f64,
    mus_n: f64,
    fc: f64,
    f0: f64,
    w: f64,
    v0: f64,
}

/// One phase of the stick-slip motion: from `t0` at `(s0, v0)` in `mode`.
#[derive(Debug, Clone, Copy)]
struct Phase {
    t0: f64,
    s0: f64,
    v0: f64,
    mode: f64,
}

impl StickSlipCase {
    fn force(&self, t: f64) -> f64 {
        self.fc + self.f0 * (self.w * t).sin()
    }

    /// Position and velocity at `t` in `phase`, by integrating
    /// `m·v' = mode²·F(t) − mode·μN` in closed form.
    fn at(&self, phase: &Phase, t: f64) -> (f64, f64) {
        let Phase { t0, s0, v0, mode } = *phase;
        let tau = t - t0;
        let (w, f0) = (self.w, self.f0);
        let g = mode * mode;
        let constant = g * self.fc - mode * self.mu_n;
        let dv = constant * tau + g * f0 / w * ((w * t0).cos() - (w * t).cos());
        let ds = 0.5 * constant * tau * tau
            + g * f0 / w * ((w * t0).cos() * tau - ((w * t).sin() - (w * t0).sin()) / w);
        (s0 + v0 * tau + ds / self.m, v0 + dv / self.m)
    }

    /// The piecewise analytic motion up to `t_end`: each slide ends at the
    /// first zero of its velocity (found by scanning and bisection to
    /// rounding), each stuck phase at the first time `|F| = μs·N` (the same
    /// way); the phases in order.
    fn exact(&self, t_end: f64) -> Vec<Phase> {
        let mut phases = vec![Phase {
            t0: 0.0,
            s0: 0.0,
            v0: self.v0,
            mode: 1.0,
        }];
        loop {
            let phase = *phases.last().unwrap();
            let ends = |t: f64| {
                if phase.mode == 0.0 {
                    self.force(t).abs() > self.mus_n
                } else {
                    phase.mode * self.at(&phase, t).1 < 0.0
                }
            };
            let Some(t) = first_true(ends, phase.t0, t_end) else {
                return phases;
            };
            let (s, _) = self.at(&phase, t);
            let f = self.force(t);
            let mode = if phase.mode != 0.0 {
                if f.abs() <= self.mus_n {
                    0.0
                } else {
                    -phase.mode
                }
            } else {
                f.signum()
            };
            phases.push(Phase {
                t0: t,
                s0: s,
                v0: 0.0,
                mode,
            });
        }
    }

    /// Position and velocity at `t` by [`StickSlipCase::exact`].
    fn state(&self, phases: &[Phase], t: f64) -> (f64, f64) {
        let phase = phases.iter().rev().find(|p| p.t0 <= t).unwrap();
        self.at(phase, t)
    }
}

/// The first `t` in `(t0, t1]` where `holds` becomes true (scanned in
/// steps of 1e-3, then bisected to rounding), or `None`.
fn first_true(holds: impl Fn(f64) -> bool, t0: f64, t1: f64) -> Option<f64> {
    let mut lo = t0;
    loop {
        let hi = (lo + 1e-3).min(t1);
        if holds(hi) {
            let mut hi = hi;
            while hi - lo > 4.0 * f64::EPSILON * hi.abs() {
                let mid = 0.5 * (lo + hi);
                if holds(mid) { hi = mid } else { lo = mid }
            }
            return Some(hi);
        }
        if hi >= t1 {
            return None;
        }
        lo = hi;
    }
}

/// The stick-slip element under a constant force within the static
/// friction: the slide ends at `t* = m·v0/(μN − F)` with one event (mode
/// `1 → 0`, the velocity set to 0), and the mass rests there at
/// `s* = v0·t*/2`; position and velocity equal the piecewise analytic
/// motion to 1e-8 up to 3·t*, with each solver.
#[test]
fn a_stuck_mass_stays_at_rest_where_it_stopped() {
    let case = StickSlipCase {
        m: 1.0,
        mu_n: 0.3,
        mus_n: 0.5,
        fc: 0.07,
        f0: 0.0,
        w: 1.0,
        v0: 0.6,
    };
    let t_star = case.m * case.v0 / (case.mu_n - case.fc);
    let t_end = 3.0 * t_star;
    let phases = case.exact(t_end);
    assert_eq!(phases.len(), 2);
    assert!((phases[1].t0 - t_star).abs() < 1e-14);
    let mut sim = Simulation::new(StickSlip);
    sim.set("Fc", case.fc)
        .unwrap()
        .set("F0", 0.0)
        .unwrap()
        .set("v0", case.v0)
        .unwrap();
    for opts in solvers(1e-10, 1e-3) {
        let sol = sim.simulate(0.0, t_end, &opts).unwrap();
        let events: Vec<_> = sol.events().iter().filter(|e| e.t > 0.0).collect();
        assert_eq!(events.len(), 1, "{:?}: {events:?}", opts);
        assert!(
            (events[0].t - t_star).abs() < 1e-9,
            "{:?}: {}",
            opts,
            events[0].t
        );
        assert_eq!(*sol["mode"].last().unwrap(), 0.0);
        assert_eq!(*sol["v"].last().unwrap(), 0.0);
        let s_star = 0.5 * case.v0 * t_star;
        assert!((sol["s"].last().unwrap() - s_star).abs() < 1e-8);
        let (ds, dv) = motion_error(&sol, t_end, |t| case.state(&phases, t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e} {dv:e}", opts);
    }
}

/// Under `F = F0·sin(w·t)` the sliding mass sticks, breaks away forward
/// where `F0·sin(w·t) = μs·N` (`w·t = asin(μs·N/F0)`), sticks again, breaks
/// away backward where `F0·sin(w·t) = −μs·N` (`w·t = π + asin(·)`), sticks
/// and breaks away forward at `w·t = 2π + asin(·)`: with each solver the
/// events that fire the clause are the analytic stops and break-aways to 1e-9 (the break-aways
/// also against those closed forms), with the analytic modes after them,
/// and position and velocity are the piecewise analytic motion to 1e-8.
/// (Stuck, the state is constant and the adaptive steps grow to seconds:
/// the break-away is seen inside such a step.)
#[test]
fn a_stuck_mass_breaks_away_where_the_force_exceeds_static_friction() {
    let case = StickSlipCase {
        m: 1.0,
        mu_n: 0.4,
        mus_n: 0.5,
        fc: 0.0,
        f0: 0.8,
        w: 1.0,
        v0: 0.05,
    };
    let t_end = 8.0;
    let phases = case.exact(t_end);
    let modes: Vec<f64> = phases.iter().map(|p| p.mode).collect();
    assert_eq!(modes, [1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 1.0]);
    let asin = (case.mus_n / case.f0).asin();
    for (n, k) in [2, 4, 6].into_iter().enumerate() {
        let exact = (asin + n as f64 * std::f64::consts::PI) / case.w;
        assert!((phases[k].t0 - exact).abs() < 1e-14);
    }
    let mode = StickSlip::STATES.iter().position(|&n| n == "mode").unwrap();
    let mut sim = Simulation::new(StickSlip);
    sim.set("muN", case.mu_n).unwrap();
    for opts in solvers(1e-10, 1e-3) {
        let sol = sim.simulate(0.0, t_end, &opts).unwrap();
        let events: Vec<_> = sol
            .events()
            .iter()
            .filter(|e| !e.fired.is_empty())
            .collect();
        assert_eq!(events.len(), phases.len() - 1, "{:?}", opts);
        for (e, p) in events.iter().zip(&phases[1..]) {
            assert!((e.t - p.t0).abs() < 1e-9, "{:?}: {} vs {}", opts, e.t, p.t0);
            assert_eq!(e.right[mode], p.mode);
        }
        let (ds, dv) = motion_error(&sol, t_end, |t| case.state(&phases, t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e} {dv:e}", opts);
    }
}

/// The sampled PI loop over 20 ticks against the hand-computed
/// recurrence, exact because `u` is held between ticks: `y_k = u_{k−1} +
/// (y_{k−1} − u_{k−1})·e^{−Ts/T}`, `e_k = r − y_k`, `I_k = I_{k−1} + Ts·e_k`,
/// `u_k = Kp·e_k + Ki·I_k`. With each solver the ticks are the events at
/// `k·Ts` (to rounding), the plant output before each and `u`, `I` after
/// it equal the recurrence's to 1e-10, and `y` at the end its closed form.
#[test]
fn a_sampled_pi_controller_follows_its_recurrence() {
    let (tc, ts, kp, ki, r) = (0.5f64, 0.1, 2.0, 1.5, 1.0);
    let t_end = 2.05;
    let index = |name: &str| PiLoop::STATES.iter().position(|&n| n == name).unwrap();
    let (iu, ii, iy) = (index("u"), index("integ"), index("y"));
    let decay = (-ts / tc).exp();
    let mut ticks = Vec::new();
    let (mut y, mut u, mut integ) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..20 {
        y = u + (y - u) * decay;
        let e = r - y;
        integ += ts * e;
        u = kp * e + ki * integ;
        ticks.push((y, u, integ));
    }
    let y_end = u + (y - u) * (-(t_end - 20.0 * ts) / tc).exp();
    for opts in solvers(1e-12, 1e-3) {
        let sol = Simulation::new(PiLoop).simulate(0.0, t_end, &opts).unwrap();
        let events = sol.events();
        assert_eq!(events.len(), ticks.len(), "{:?}", opts);
        for (k, (e, &(y, u, integ))) in events.iter().zip(&ticks).enumerate() {
            assert!((e.t - ts * (k + 1) as f64).abs() < 1e-14);
            assert!((e.left[iy] - y).abs() < 1e-10, "{:?} tick {k}: y", opts);
            assert!((e.right[iu] - u).abs() < 1e-10, "{:?} tick {k}: u", opts);
            assert!(
                (e.right[ii] - integ).abs() < 1e-10,
                "{:?} tick {k}: I",
                opts
            );
        }
        assert!((sol["y"].last().unwrap() - y_end).abs() < 1e-10);
    }
}

/// The largest error of all three states of a solution against a reference
/// solution, on a grid of 2001 points of `[0, t_end]`.
fn chua_error(
    sol: &modia_runtime::Solution,
    reference: &modia_runtime::Solution,
    t_end: f64,
) -> f64 {
    let mut err = 0.0f64;
    for i in 0..=2000 {
        let t = t_end * i as f64 / 2000.0;
        for name in ["x", "y", "z"] {
            err = err.max((sol.at(name, t).unwrap() - reference.at(name, t).unwrap()).abs());
        }
    }
    err
}

/// Chua's circuit over 2 time units at rtol 1e-6 against the same model
/// at rtol 1e-12: with its piecewise-linear diode (the kinks `x = ±1` are
/// events) the error is within 10× of the smooth cubic diode's and below
/// 1e-5 (it was 140× worse before events; with `noEvent` around the
/// `abs` terms it is 1.3e-4 with Tsit5), with Tsit5 and Rodas4.
#[test]
fn chuas_circuit_with_a_piecewise_linear_diode_is_as_accurate_as_a_smooth_one() {
    let t_end = 2.0;
    let tight = Options::default().rtol(1e-12).atol(1e-14);
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let opts = Options::default().rtol(1e-6).solver(solver);
        let pwl = chua_error(
            &Simulation::new(Chua).simulate(0.0, t_end, &opts).unwrap(),
            &Simulation::new(Chua).simulate(0.0, t_end, &tight).unwrap(),
            t_end,
        );
        let smooth = chua_error(
            &Simulation::new(ChuaCubic)
                .simulate(0.0, t_end, &opts)
                .unwrap(),
            &Simulation::new(ChuaCubic)
                .simulate(0.0, t_end, &tight)
                .unwrap(),
            t_end,
        );
        assert!(
            pwl < 10.0 * smooth && pwl < 1e-5,
            "{solver:?}: {pwl:e} vs {smooth:e}"
        );
    }
}

/// The stop model's squared position at `t = 7` (after two hits, four
/// crossings whose times move with the parameters) differentiated with
/// respect to the stop's stiffness `c` and place `s_max` by forward mode
/// and the adjoint, with Tsit5 and Rodas4 at rtol 1e-10, against
/// Richardson-extrapolated central differences of the analytic solution
/// (steps 1e-3 and 5e-4 relative: truncation O(δ⁴) and rounding both far
/// below 1e-10), to 1e-6 relative to the gradient's norm and to each
/// component (the one for `c` is a thousand times smaller).
#[test]
fn gradients_of_the_stop_position_cross_its_events() {
    let case = StopCase { c: 100.0, ..STOP };
    let t_obs = 7.0;
    let loss_of = |c: f64, s_max: f64| {
        let (s, _) = StopCase { c, s_max, ..case }.state(t_obs);
        s * s
    };
    let central = |k: usize, delta: f64| {
        let base = [case.c, case.s_max];
        let d = delta * base[k];
        let (mut up, mut down) = (base, base);
        up[k] += d;
        down[k] -= d;
        (loss_of(up[0], up[1]) - loss_of(down[0], down[1])) / (2.0 * d)
    };
    let exact: Vec<f64> = (0..2)
        .map(|k| (4.0 * central(k, 5e-4) - central(k, 1e-3)) / 3.0)
        .collect();
    let norm = exact.iter().map(|g| g * g).sum::<f64>().sqrt();
    let loss = CheckpointMse::new(&["s"], vec![t_obs], vec![vec![0.0]]).unwrap();
    let mut sim = Simulation::new(Stop);
    sim.set("c", case.c).unwrap();
    for solver in [Solver::Tsit5, Solver::Rodas4] {
        let opts = Options::default().rtol(1e-10).atol(1e-12).solver(solver);
        let prob = sim.problem(0.0, 7.5, &opts).unwrap();
        for method in [Method::Forward { width: 2 }, Method::Adjoint] {
            let g = prob
                .gradient(&loss, &Wrt::params(&["c", "s_max"]), method)
                .unwrap();
            assert!((g.value - loss_of(case.c, case.s_max)).abs() < 1e-9);
            for (a, b) in g.gradient.iter().zip(&exact) {
                assert!(
                    (a - b).abs() < 1e-6 * norm,
                    "{solver:?} {method:?}: {a} vs {b}"
                );
            }
        }
    }
}
