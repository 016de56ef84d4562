//! The double-lane-change inputs: maneuvers p1..p4 (spec §8) and the steering
//! profile δ(t) (spec §7, assumptions A4 and A5).
//!
//! A maneuver is `p_DLC = [δ_max, T, S, O, T_F]` with `T_R ≡ 0`. The steering
//! is four half-sine pulses of duration `T` and peak `δ_max`, with signs
//! `+, -, -, +`, starting at `t0 = 1 s` and separated by `S`, `O`, `S` seconds
//! of straight driving.

use modia_runtime::Scalar;
use std::f64::consts::PI;

/// Start time `t0` of the double lane change, in s (spec §7, assumption A5).
pub const DLC_START: f64 = 1.0;

/// End of every simulation, in s (spec §8: `t ∈ [0, 15] s`).
pub const SIMULATION_END: f64 = 15.0;

/// Signs of the four steering pulses: turn left, straighten, turn right, straighten.
pub const PULSE_SIGNS: [f64; 4] = [1.0, -1.0, -1.0, 1.0];

/// One double-lane-change maneuver `p_DLC = [δ_max, T, S, O, T_F]` (spec §8).
///
/// The rear torque is zero in every maneuver of the paper and is not stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maneuver {
    /// Peak absolute steering angle δ_max, in rad.
    pub delta_max: f64,
    /// Duration `T` of each steering pulse (the "turn time"), in s; must be positive.
    pub turn_time: f64,
    /// Straight phase `S` between the two pulses of a lane change, in s.
    pub switch_time: f64,
    /// Straight phase `O` on the oncoming lane, between the lane changes, in s.
    pub oncoming_time: f64,
    /// Constant front-wheel drive torque `T_F`, in N m.
    pub torque_front: f64,
}

impl Maneuver {
    /// p1, the training maneuver: δ_max = π/8, T = 1, S = 1, O = 2, T_F = 1000.
    pub const P1: Maneuver = Maneuver {
        delta_max: PI / 8.0,
        turn_time: 1.0,
        switch_time: 1.0,
        oncoming_time: 2.0,
        torque_front: 1000.0,
    };
    /// p2, validation with a three times longer time on the oncoming lane (O = 6).
    pub const P2: Maneuver = Maneuver {
        oncoming_time: 6.0,
        ..Self::P1
    };
    /// p3, validation with five times longer pulses (T = 5); no longer a DLC within 15 s.
    pub const P3: Maneuver = Maneuver {
        turn_time: 5.0,
        ..Self::P1
    };
    /// p4, validation with half the steering level (δ_max = π/16).
    pub const P4: Maneuver = Maneuver {
        delta_max: PI / 16.0,
        ..Self::P1
    };

    /// p5, an extra training maneuver for the study beyond the paper: a
    /// smaller steering level (δ_max = π/24), so that p4's π/16 lies
    /// between trained levels.
    pub const P5: Maneuver = Maneuver {
        delta_max: PI / 24.0,
        ..Self::P1
    };
    /// p6, an extra training maneuver with other timings (T = 3, O = 4).
    pub const P6: Maneuver = Maneuver {
        turn_time: 3.0,
        oncoming_time: 4.0,
        ..Self::P1
    };

    /// The four maneuvers of the paper with their names, in order.
    pub const ALL: [(&'static str, Maneuver); 4] = [
        ("p1", Self::P1),
        ("p2", Self::P2),
        ("p3", Self::P3),
        ("p4", Self::P4),
    ];

    /// The maneuver called `name` (`"p1"` .. `"p4"`), if there is one.
    pub fn named(name: &str) -> Option<Maneuver> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|&(_, m)| m)
    }

    /// Start times `a_1..a_4` of the four pulses (spec §7).
    pub fn pulse_starts(&self) -> [f64; 4] {
        let (t, s, o) = (self.turn_time, self.switch_time, self.oncoming_time);
        let a1 = DLC_START;
        let a2 = a1 + t + s;
        let a3 = a2 + t + o;
        let a4 = a3 + t + s;
        [a1, a2, a3, a4]
    }

    /// The pulse windows `[a_k, a_k + T]` with their signs, in time order.
    pub fn pulse_windows(&self) -> [(f64, f64, f64); 4] {
        let a = self.pulse_starts();
        std::array::from_fn(|k| (a[k], a[k] + self.turn_time, PULSE_SIGNS[k]))
    }

    /// End of the double lane change, `t0 + 4T + 2S + O`, in s.
    pub fn dlc_end(&self) -> f64 {
        self.pulse_starts()[3] + self.turn_time
    }

    /// The steering angle δ(t) of this maneuver in `f64` (see [`steering`]).
    pub fn delta(&self, t: f64) -> f64 {
        steering(
            t,
            self.delta_max,
            self.turn_time,
            self.switch_time,
            self.oncoming_time,
        )
    }

    /// The kinks of δ(t) strictly inside `(0, t_end)`, sorted and without
    /// duplicates: the pulse ends `{a_k, a_k + T}` (spec §7).
    ///
    /// δ is continuous but its slope jumps there, so an ODE solver should step
    /// onto these times exactly (`tstops`) or be restarted at them.
    pub fn breakpoints(&self, t_end: f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(8);
        for (start, end, _) in self.pulse_windows() {
            for t in [start, end] {
                if t > 0.0 && t < t_end && out.last() != Some(&t) {
                    out.push(t);
                }
            }
        }
        out
    }
}

/// The double-lane-change steering angle δ(t) (spec §7).
///
/// ```text
/// a1 = 1,  a2 = a1 + T + S,  a3 = a2 + T + O,  a4 = a3 + T + S
/// δ(t) = sgn_k δ_max sin(π (t - a_k) / T)   for a_k <= t <= a_k + T,  sgn = (+, -, -, +)
/// δ(t) = 0                                 otherwise
/// ```
///
/// Generic over the scalar in every argument, so a simulation can be
/// differentiated with respect to time and to the maneuver parameters. The
/// pulse a time falls in is chosen on real parts; `turn` must be positive.
/// δ is continuous, `|δ| <= |δ_max|`, and `δ = ±δ_max` at mid-pulse.
#[inline]
pub fn steering<T: Scalar>(t: T, delta_max: T, turn: T, switch: T, oncoming: T) -> T {
    let a1 = T::constant(DLC_START);
    let a2 = a1 + turn + switch;
    let a3 = a2 + turn + oncoming;
    let a4 = a3 + turn + switch;
    let tv = t.value();
    let tt = turn.value();
    for (a, sign) in [(a1, 1.0), (a2, -1.0), (a3, -1.0), (a4, 1.0)] {
        let av = a.value();
        if tv < av {
            break;
        }
        if tv <= av + tt {
            return delta_max * ((t - a) / turn * PI).sin() * sign;
        }
    }
    T::constant(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_finds_every_maneuver() {
        assert_eq!(Maneuver::named("p3"), Some(Maneuver::P3));
        assert_eq!(Maneuver::named("p5"), None);
        assert_eq!(Maneuver::P2.oncoming_time, 6.0);
        assert_eq!(Maneuver::P4.delta_max, PI / 16.0);
        assert_eq!(Maneuver::P1.dlc_end(), 9.0);
        assert_eq!(Maneuver::P2.dlc_end(), 13.0);
    }

    #[test]
    fn zero_switch_time_merges_breakpoints() {
        let m = Maneuver {
            switch_time: 0.0,
            ..Maneuver::P1
        };
        assert_eq!(m.breakpoints(100.0), vec![1.0, 2.0, 3.0, 5.0, 6.0, 7.0]);
    }
}
