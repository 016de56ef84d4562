//! Physical models with events (issue 12), written in the modeling language
//! and checked against piecewise analytic solutions: a mass against a hard
//! stop, Coulomb friction, Chua's circuit, a sampled PI controller.

use modia_runtime::{Model, Options, SimError, Simulation, Solver, model};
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
        assert_eq!(events.len(), crossings.len(), "{:?}", opts.solver);
        for (e, &t) in events.iter().zip(&crossings) {
            assert_eq!(e.switched, ["s > s_max"]);
            assert!((e.t - t).abs() < 1e-9, "{:?}: {} vs {t}", opts.solver, e.t);
        }
        let (ds, dv) = motion_error(&sol, t_end, |t| STOP.state(t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e}, {dv:e}", opts.solver);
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
                assert_eq!(relation, "v > 0", "{:?}", opts.solver);
                assert!((t - t_star).abs() < 1e-6, "{t} vs {t_star}");
            }
            other => panic!("{:?}: {other:?}", opts.solver),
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
        assert_eq!(events.len(), 1, "{:?}: {events:?}", opts.solver);
        assert!(
            (events[0].t - t_star).abs() < 1e-9,
            "{:?}: {}",
            opts.solver,
            events[0].t
        );
        assert_eq!(*sol["mode"].last().unwrap(), 0.0);
        assert_eq!(*sol["v"].last().unwrap(), 0.0);
        let s_star = 0.5 * case.v0 * t_star;
        assert!((sol["s"].last().unwrap() - s_star).abs() < 1e-8);
        let (ds, dv) = motion_error(&sol, t_end, |t| case.state(&phases, t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e} {dv:e}", opts.solver);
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
        assert_eq!(events.len(), phases.len() - 1, "{:?}", opts.solver);
        for (e, p) in events.iter().zip(&phases[1..]) {
            assert!(
                (e.t - p.t0).abs() < 1e-9,
                "{:?}: {} vs {}",
                opts.solver,
                e.t,
                p.t0
            );
            assert_eq!(e.right[mode], p.mode);
        }
        let (ds, dv) = motion_error(&sol, t_end, |t| case.state(&phases, t));
        assert!(ds < 1e-8 && dv < 1e-8, "{:?}: {ds:e} {dv:e}", opts.solver);
    }
}
