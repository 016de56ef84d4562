//! The reference model simulated at tight tolerance against the figures of
//! the spec's independent implementation (§11).

use gbm_vehicle::Maneuver;
use gbm_vehicle::experiment::{REFERENCE, run};

#[test]
fn every_maneuver_matches_the_spec_figures() {
    for ((name, maneuver), (ref_name, reference)) in Maneuver::ALL.iter().zip(REFERENCE) {
        assert_eq!(*name, ref_name);
        let sol = run(maneuver, 1e-10, 1e-12, 0.05).unwrap();
        for (t, figures) in [(10.0, reference.at_10), (15.0, reference.at_15)] {
            let got = ["x", "y", "psi"].map(|s| sol.at(s, t).unwrap());
            // The spec prints x, y to 1e-3 m and ψ to 1e-4 rad: agree to the printed digit.
            for (k, tol) in [(0, 5.1e-4), (1, 5.1e-4), (2, 5.1e-5)] {
                assert!(
                    (got[k] - figures[k]).abs() <= tol,
                    "{name} at {t} s: {} = {}, spec {}",
                    ["x", "y", "psi"][k],
                    got[k],
                    figures[k]
                );
            }
        }
    }
}

#[test]
fn p1_reaches_the_spec_lateral_offset_and_speed() {
    let sol = run(&Maneuver::P1, 1e-10, 1e-12, 0.05).unwrap();
    let (k_max, y_max) = sol["y"]
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |best, (k, &y)| {
            if y.abs() > best.1 { (k, y.abs()) } else { best }
        });
    // §11: max |y| = 30.54 m at 6.20 s (on the 0.05 s grid); speed 30.0–40.6 m/s.
    assert!((y_max - 30.54).abs() < 0.005, "max |y| = {y_max}");
    assert!(
        (sol.t()[k_max] - 6.20).abs() < 1e-9,
        "at t = {}",
        sol.t()[k_max]
    );
    let speed: Vec<f64> = sol["xdot"]
        .iter()
        .zip(&sol["ydot"])
        .map(|(a, b)| a.hypot(*b))
        .collect();
    let top = speed.iter().cloned().fold(0.0, f64::max);
    assert!((top - 40.6).abs() < 0.05, "top speed {top}");
}
