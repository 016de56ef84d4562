//! The double-lane-change steering of spec §7 and the maneuvers of spec §8.

use gbm_vehicle::maneuver::{DLC_START, PULSE_SIGNS, SIMULATION_END};
use gbm_vehicle::{Maneuver, steering};
use modia_runtime::Scalar;
use modia_runtime::num_dual::DualSVec64;
use std::f64::consts::PI;

const ALL: [Maneuver; 4] = [Maneuver::P1, Maneuver::P2, Maneuver::P3, Maneuver::P4];

#[test]
fn maneuver_parameters_are_those_of_spec_section_8() {
    let rows = [
        ("p1", PI / 8.0, 1.0, 1.0, 2.0),
        ("p2", PI / 8.0, 1.0, 1.0, 6.0),
        ("p3", PI / 8.0, 5.0, 1.0, 2.0),
        ("p4", PI / 16.0, 1.0, 1.0, 2.0),
    ];
    for (k, (name, delta_max, t, s, o)) in rows.into_iter().enumerate() {
        let m = Maneuver::named(name).unwrap();
        assert_eq!(Maneuver::ALL[k], (name, m));
        assert_eq!(
            (
                m.delta_max,
                m.turn_time,
                m.switch_time,
                m.oncoming_time,
                m.torque_front
            ),
            (delta_max, t, s, o, 1000.0)
        );
    }
}

#[test]
fn breakpoints_are_the_pulse_ends_of_the_table() {
    let b = |m: Maneuver| m.breakpoints(SIMULATION_END);
    assert_eq!(b(Maneuver::P1), [1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 8.0, 9.0]);
    assert_eq!(
        b(Maneuver::P2),
        [1.0, 2.0, 3.0, 4.0, 10.0, 11.0, 12.0, 13.0]
    );
    assert_eq!(b(Maneuver::P3), [1.0, 6.0, 7.0, 12.0, 14.0]);
    assert_eq!(b(Maneuver::P4), [1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 8.0, 9.0]);
    // Strictly inside the span.
    assert_eq!(
        Maneuver::P1.breakpoints(9.0),
        [1.0, 2.0, 3.0, 4.0, 6.0, 7.0, 8.0]
    );
    assert_eq!(
        Maneuver::P3.breakpoints(f64::INFINITY),
        [1.0, 6.0, 7.0, 12.0, 14.0, 19.0, 20.0, 25.0]
    );
}

#[test]
fn pulse_windows_are_those_of_the_table() {
    let w = |m: Maneuver| m.pulse_windows();
    assert_eq!(
        w(Maneuver::P1),
        [
            (1.0, 2.0, 1.0),
            (3.0, 4.0, -1.0),
            (6.0, 7.0, -1.0),
            (8.0, 9.0, 1.0)
        ]
    );
    assert_eq!(
        w(Maneuver::P2),
        [
            (1.0, 2.0, 1.0),
            (3.0, 4.0, -1.0),
            (10.0, 11.0, -1.0),
            (12.0, 13.0, 1.0)
        ]
    );
    assert_eq!(
        w(Maneuver::P3),
        [
            (1.0, 6.0, 1.0),
            (7.0, 12.0, -1.0),
            (14.0, 19.0, -1.0),
            (20.0, 25.0, 1.0)
        ]
    );
    assert_eq!(w(Maneuver::P4), w(Maneuver::P1));
    assert_eq!(Maneuver::P3.pulse_starts()[0], DLC_START);
}

#[test]
fn steering_is_continuous_at_every_breakpoint() {
    for m in ALL {
        let slope_bound = m.delta_max * PI / m.turn_time;
        for b in m.breakpoints(f64::INFINITY) {
            assert!(
                m.delta(b).abs() <= 1e-15,
                "{m:?}: delta({b}) = {}",
                m.delta(b)
            );
            for eps in [1e-6, 1e-9, 1e-12] {
                let jump = (m.delta(b + eps) - m.delta(b - eps)).abs();
                assert!(
                    jump <= slope_bound * eps * (1.0 + 1e-6) + 1e-15,
                    "{m:?}: jump {jump} over ±{eps} at {b}"
                );
            }
        }
    }
}

#[test]
fn steering_is_bounded_and_peaks_at_mid_pulse_with_the_right_signs() {
    for m in ALL {
        for i in 0..=30_000 {
            let t = i as f64 * 1e-3;
            assert!(
                m.delta(t).abs() <= m.delta_max,
                "{m:?}: |delta({t})| > delta_max"
            );
        }
        for ((start, end, sign), expected_sign) in m.pulse_windows().into_iter().zip(PULSE_SIGNS) {
            assert_eq!(sign, expected_sign);
            let mid = 0.5 * (start + end);
            assert!(
                (m.delta(mid) - sign * m.delta_max).abs() <= 1e-15,
                "{m:?}: delta({mid}) = {}",
                m.delta(mid)
            );
            // Quarter points: sin(pi/4).
            let quarter = start + 0.25 * m.turn_time;
            assert!((m.delta(quarter) - sign * m.delta_max * 0.5f64.sqrt()).abs() <= 1e-14);
        }
    }
    // The signs of the lane changes: left, straighten, right, straighten.
    let m = Maneuver::P1;
    assert!(m.delta(1.5) > 0.0 && m.delta(3.5) < 0.0 && m.delta(6.5) < 0.0 && m.delta(8.5) > 0.0);
}

#[test]
fn p3_steers_only_inside_its_long_pulses() {
    let m = Maneuver::P3;
    let sign_on = |a: f64, b: f64| -> Vec<f64> {
        (1..1000)
            .map(|i| m.delta(a + (b - a) * i as f64 / 1000.0).signum())
            .collect()
    };
    let zero_on =
        |a: f64, b: f64| (1..1000).all(|i| m.delta(a + (b - a) * i as f64 / 1000.0) == 0.0);
    assert!(sign_on(1.0, 6.0).iter().all(|&s| s == 1.0));
    assert!(sign_on(7.0, 12.0).iter().all(|&s| s == -1.0));
    assert!(sign_on(14.0, 19.0).iter().all(|&s| s == -1.0));
    assert!(sign_on(20.0, 25.0).iter().all(|&s| s == 1.0));
    assert!(
        zero_on(0.0, 1.0)
            && zero_on(6.0, 7.0)
            && zero_on(12.0, 14.0)
            && zero_on(19.0, 20.0)
            && zero_on(25.0, 40.0)
    );
    // The cut pulse 3 is still steering at the end of the simulation.
    assert!((m.delta(SIMULATION_END) + m.delta_max * (PI / 5.0).sin()).abs() <= 1e-15);
}

#[test]
fn generic_steering_has_the_derivatives_of_the_formula() {
    type D = DualSVec64<5>;
    // Seeds: t, delta_max, T, S, O.
    let m = Maneuver::P1;
    let seed = |k: usize, v: f64| {
        let mut s = [0.0; 5];
        s[k] = 1.0;
        D::with_partials(v, &s)
    };
    let args = [m.delta_max, m.turn_time, m.switch_time, m.oncoming_time];
    for t in [0.5, 1.3, 3.25, 6.8, 8.4, 9.5] {
        let d = steering(
            seed(0, t),
            seed(1, args[0]),
            seed(2, args[1]),
            seed(3, args[2]),
            seed(4, args[3]),
        );
        assert_eq!(d.value(), m.delta(t));
        let f = |x: [f64; 5]| steering(x[0], x[1], x[2], x[3], x[4]);
        let x0 = [t, args[0], args[1], args[2], args[3]];
        for k in 0..5 {
            let h = 1e-6;
            let (mut up, mut down) = (x0, x0);
            up[k] += h;
            down[k] -= h;
            let fd = (f(up) - f(down)) / (2.0 * h);
            assert!(
                (d.partial(k) - fd).abs() <= 1e-7 * (1.0 + fd.abs()),
                "t = {t}, seed {k}: {} vs {fd}",
                d.partial(k)
            );
        }
    }
    // Outside the pulses there is no steering, and no derivative.
    let d = steering(
        seed(0, 5.0),
        seed(1, 0.4),
        seed(2, 1.0),
        seed(3, 1.0),
        seed(4, 2.0),
    );
    assert_eq!((0..5).map(|k| d.partial(k)).collect::<Vec<_>>(), [0.0; 5]);
}
