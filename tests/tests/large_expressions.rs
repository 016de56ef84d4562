//! Issue 10, defect 1: a sum of 10⁵ terms and expressions nested 10³ deep
//! compile through the real `model!` macro, and rustc compiles what it
//! generates. The models are written by `build.rs`. On the development
//! machine (2 cores, test profile: opt-level 2, line tables) this file
//! took 7 min 8 s to build while the event code (the observation in dual
//! numbers of the event iteration) was instantiated for every model, and
//! 2 min 28 s (with modia-macros and modia-runtime rebuilt) once
//! `events::continuous_never_here!` left it out of models without events;
//! LLVM is most of it (142 s of 166 s at opt-level 0), on `observe` with
//! its 10⁵ products.
//! Before, rustc overflowed its stack at 1250 terms.

use modia_runtime::{Options, Simulation, model};

include!(concat!(env!("OUT_DIR"), "/large_expressions.rs"));

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

#[test]
fn sums_of_100000_terms_are_their_values() {
    let sol = Simulation::new(LargeSums)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    let n = 100_000.0f64;
    for t in [0.0, 1.0] {
        let x = sol.at("x", t).unwrap();
        let y = sol.at("y", t).unwrap();
        let s = sol.at("s", t).unwrap();
        assert!(
            (y - n * (n + 1.0) / 2.0 * x).abs() <= 1e-12 * y.abs(),
            "{y} at {t}"
        );
        assert!((s - n * x).abs() <= 1e-12 * s.abs(), "{s} at {t}");
    }
}

#[test]
fn expressions_nested_1000_deep_are_their_values() {
    let sol = Simulation::new(DeepNesting)
        .simulate(0.0, 1.0, &tight())
        .unwrap();
    for t in [0.0, 1.0] {
        let x = sol.at("x", t).unwrap();
        let sines = (0..1000).fold(x, |acc, _| acc.sin());
        assert_eq!(sol.at("w", t).unwrap(), x);
        assert!((sol.at("z", t).unwrap() - sines).abs() < 1e-15, "at {t}");
        assert_eq!(sol.at("u", t).unwrap(), x);
        // The first level whose threshold x reaches (as build.rs writes them).
        let level = (0..1000).find(|&k| x >= 1.0005 - k as f64 / 1000.0);
        assert_eq!(sol.at("v", t).unwrap(), level.map_or(x, |k| k as f64));
    }
    assert_eq!(sol.at("v", 0.0).unwrap(), 1.0);
    let x1 = sol.at("x", 1.0).unwrap();
    assert_eq!(sol.at("v", 1.0).unwrap(), (1000.5 - 1000.0 * x1).ceil());
}
