//! Algebraic loops through the whole pipeline: tearing, linear loops solved
//! directly, nonlinear loops by Newton with exact dual derivatives.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::num_dual::Dual64;
use modia_runtime::{BlockKind, Model, Options, Scalar, Simulation, model, solve};
use modia_runtime::{newton_stats, reset_newton_stats};

model! {
    /// A Wheatstone bridge (R1..R4) whose detector branch, R5 in series
    /// with a capacitor, charges from the bridge's imbalance: the node
    /// potentials and branch currents form one linear loop.
    pub model Bridge {
        param V = 10, R1 = 1, R2 = 2, R3 = 3, R4 = 4, R5 = 5, C = 0.01;
        var vb, vc, i1, i2, i3, i4, i5, vC(init = 0);
        equations {
            i1 = (V - vb) / R1;
            i2 = (V - vc) / R2;
            i3 = vb / R3;
            i4 = vc / R4;
            R5 * i5 = vb - vC - vc;
            C * der(vC) = i5;
            i1 = i3 + i5;
            i2 + i5 = i4;
        }
    }

    /// A sine source driving a resistor, a diode and a capacitor in series:
    /// for a given capacitor voltage, the resistor voltage, the diode
    /// voltage and the current form a nonlinear loop.
    pub model DiodeCircuit {
        param A = 5, w = 6.283185307179586, R = 100, C = 0.001, Is = 1e-12, Vt = 0.025;
        var vS, vR, vD(start = 0.6), i, vC(init = 0);
        equations {
            vS = A * sin(w * time);
            vS = vR + vD + vC;
            vR = R * i;
            i = Is * (exp(vD / Vt) - 1);
            C * der(vC) = i;
        }
    }
}

fn tight() -> Options {
    Options::default().rtol(1e-10).atol(1e-12)
}

#[test]
fn the_bridge_is_one_linear_torn_loop() {
    let s = Bridge.structure();
    let loops: Vec<_> = s
        .blocks
        .iter()
        .filter(|b| b.kind != BlockKind::Explicit)
        .collect();
    assert_eq!(loops.len(), 1, "{s}");
    let l = loops[0];
    assert_eq!(l.kind, BlockKind::Linear);
    assert_eq!(l.equations.len(), 7);
    assert_eq!(l.tearing_variables.len(), 1, "{s}");
    assert_eq!(l.residuals.len(), 1);
    assert!(
        s.to_string().contains("linear loop, tearing variables"),
        "{s}"
    );
}

#[test]
fn the_bridge_charges_its_capacitor_as_the_thevenin_equivalent() {
    let (v, r1, r2, r3, r4, r5, c) = (10.0, 1.0, 2.0, 3.0, 4.0, 5.0, 0.01);
    let vth = v * (r3 / (r1 + r3) - r4 / (r2 + r4));
    let rth = r1 * r3 / (r1 + r3) + r2 * r4 / (r2 + r4);
    let tau = (rth + r5) * c;
    let sol = Simulation::new(Bridge)
        .simulate(0.0, 0.2, &tight().saveat_every(0.02))
        .unwrap();
    for (k, &t) in sol.t().iter().enumerate() {
        let exact = vth * (1.0 - (-t / tau).exp());
        assert!(
            (sol["vC"][k] - exact).abs() < 1e-9,
            "t = {t}: {} vs {exact}",
            sol["vC"][k]
        );
        // Kirchhoff at node b holds in the observed loop variables.
        let (i1, i3, i5) = (sol["i1"][k], sol["i3"][k], sol["i5"][k]);
        assert!((i1 - i3 - i5).abs() < 1e-12);
    }
}

/// The diode circuit's right-hand side with the loop solved by bisection:
/// an independent reference for `der(vC)`.
fn diode_reference_rhs(t: f64, vc: f64) -> f64 {
    let (a, w, r, c, is, vt) = (5.0, std::f64::consts::TAU, 100.0, 1e-3, 1e-12, 0.025);
    let vs = a * (w * t).sin();
    // f(vD) = vS − vC − vD − R·Is·(exp(vD/Vt) − 1) decreases in vD.
    let f = |vd: f64| vs - vc - vd - r * is * ((vd / vt).exp_m1());
    let (mut lo, mut hi) = (-20.0, 1.5);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let vd = 0.5 * (lo + hi);
    is * (vd / vt).exp_m1() / c
}

#[test]
fn the_diode_loop_agrees_with_a_hand_solved_reference() {
    let s = DiodeCircuit.structure();
    let l = s
        .blocks
        .iter()
        .find(|b| b.kind == BlockKind::Nonlinear)
        .unwrap_or_else(|| panic!("no nonlinear loop in\n{s}"));
    assert_eq!(l.tearing_variables, &["vD"], "{s}");
    assert_eq!(l.unknowns.len(), 3);

    reset_newton_stats();
    let sol = Simulation::new(DiodeCircuit)
        .simulate(0.0, 1.0, &tight().saveat_every(0.1))
        .unwrap();
    // This thread's counters: the solve and the observations at the save
    // points (parallel tests count on their own threads).
    let thread = newton_stats();
    // The solver's statistics: the Newton work of the solve itself.
    let solve = sol.stats();
    println!(
        "diode loop: {} Newton solves, {} iterations ({:.2} per solve) in the solve \
         ({} derivative evaluations); {} solves, {} iterations, at most {} in one, with the observer",
        solve.newton_solves,
        solve.newton_iterations,
        solve.newton_iterations as f64 / solve.newton_solves as f64,
        solve.derivative_evaluations,
        thread.solves,
        thread.iterations,
        thread.max_iterations
    );
    // One loop solve per derivative evaluation; 11 more for the save points.
    assert_eq!(solve.newton_solves, solve.derivative_evaluations as u64);
    assert_eq!(thread.solves, solve.newton_solves + 11, "{thread:?}");
    assert!(solve.newton_iterations <= thread.iterations);
    assert!(
        solve.newton_iterations >= solve.newton_solves && thread.max_iterations <= 20,
        "{thread:?}"
    );

    // Reference: RK4 with the loop solved by bisection, 20 000 steps.
    let n = 20_000;
    let h = 1.0 / n as f64;
    let mut vc = 0.0;
    let mut reference = vec![0.0];
    for k in 0..n {
        let t = k as f64 * h;
        let k1 = diode_reference_rhs(t, vc);
        let k2 = diode_reference_rhs(t + h / 2.0, vc + h / 2.0 * k1);
        let k3 = diode_reference_rhs(t + h / 2.0, vc + h / 2.0 * k2);
        let k4 = diode_reference_rhs(t + h, vc + h * k3);
        vc += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        if (k + 1) % 2000 == 0 {
            reference.push(vc);
        }
    }
    for (k, &t) in sol.t().iter().enumerate() {
        let got = sol["vC"][k];
        assert!(
            (got - reference[k]).abs() < 1e-7,
            "t = {t}: {got} vs {}",
            reference[k]
        );
        // The loop's equations hold in the observed variables.
        let (vs, vr, vd, i) = (sol["vS"][k], sol["vR"][k], sol["vD"][k], sol["i"][k]);
        assert!((vs - vr - vd - got).abs() < 1e-9);
        assert!((vr - 100.0 * i).abs() < 1e-9);
    }
    // The capacitor charged towards the peak minus a diode drop.
    assert!(
        reference[10] > 3.5 && reference[10] < 5.0,
        "{}",
        reference[10]
    );
}

#[test]
fn dual_derivatives_through_the_nonlinear_loop_match_central_differences() {
    let mut p = vec![0.0; DiodeCircuit::PARAMETERS.len()];
    DiodeCircuit.resolve_parameters(&vec![None; p.len()], &mut p);
    let r = DiodeCircuit::PARAMETERS
        .iter()
        .position(|&n| n == "R")
        .unwrap();
    let (t, x) = (0.2, [1.3]);

    // The right-hand side: d der(vC) / dR at one point.
    let rhs = |p: &[f64]| {
        let mut dx = [0.0];
        DiodeCircuit.derivatives(t, &x, p, &(), &mut dx).unwrap();
        dx[0]
    };
    let pd: Vec<Dual64> = p
        .iter()
        .enumerate()
        .map(|(k, &v)| Dual64::new(v, if k == r { 1.0 } else { 0.0 }))
        .collect();
    let mut dx = [Dual64::from(0.0)];
    DiodeCircuit
        .derivatives(Dual64::from(t), &[Dual64::from(x[0])], &pd, &(), &mut dx)
        .unwrap();
    let hstep = 1e-4 * p[r];
    let (mut up, mut down) = (p.clone(), p.clone());
    up[r] += hstep;
    down[r] -= hstep;
    let fd = (rhs(&up) - rhs(&down)) / (2.0 * hstep);
    assert!((dx[0].re - rhs(&p)).abs() < 1e-14 * rhs(&p).abs().max(1.0));
    assert!(
        (dx[0].eps - fd).abs() < 1e-6 * fd.abs(),
        "{} vs {fd}",
        dx[0].eps
    );

    // The trajectory: d vC(1) / dR through the solver.
    let final_vc = |p: &[f64]| {
        let tr = solve(&DiodeCircuit, &(), p, &[0.0], 0.0, 1.0, &tight()).unwrap();
        tr.final_state()[0]
    };
    let tr = solve(
        &DiodeCircuit,
        &(),
        &pd,
        &[Dual64::from(0.0)],
        0.0,
        1.0,
        &tight(),
    )
    .unwrap();
    let exact = tr.final_state()[0].partial(0);
    let fd = (final_vc(&up) - final_vc(&down)) / (2.0 * hstep);
    assert!((exact - fd).abs() < 1e-6 * fd.abs(), "{exact} vs {fd}");
}

#[test]
fn generated_loop_code_reads_as_a_torn_block() {
    let src = DiodeCircuit::SOURCE;
    assert!(src.contains("nonlinear loop (block"), "{src}");
    assert!(
        src.contains("::modia_runtime::__private::TornBlock<T, 1,"),
        "{src}"
    );
    assert!(src.contains("solve_nonlinear"), "{src}");
    assert!(
        Bridge::SOURCE.contains("solve_linear"),
        "{}",
        Bridge::SOURCE
    );
}

model! {
    /// `a² + a·b = 1 + x` with `b = a`: Newton from `start = 0` meets a
    /// Jacobian `4a` that is zero.
    pub model FromZero {
        var x(init = 1.0), a(start = 0.0), b;
        equations {
            der(x) = -x;
            a * a + a * b = 1 + x;
            b = a;
        }
    }
}

/// A singular iteration matrix is said as such, at the time and with the
/// values where it happened, not as "did not converge" (issue 15).
#[test]
fn a_singular_iteration_matrix_is_named_with_the_point() {
    let err = Simulation::new(FromZero)
        .simulate(0.0, 1.0, &Options::default())
        .unwrap_err();
    let text = err.to_string();
    assert!(text.contains("at t = 0"), "{text}");
    assert!(
        text.contains("has a singular iteration matrix at a = 0: its equations do not determine `a` there; give `a` a `start` value away from this point"),
        "{text}"
    );
}

/// The generated reverse sweep of every model of this file equals the
/// dual-number vector–Jacobian product to 1e-12 at random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Bridge, &(), 1);
    vjp_check::check(&DiodeCircuit, &(), 2);
}
