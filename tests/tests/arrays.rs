//! Arrays in the modelling language: constants, array variables and
//! parameters, for-equations with boundary sections, element-wise
//! equations, reductions and arrays of components, against analytic
//! solutions and against the same models written scalar by hand.

use modia_runtime::ann::{Activation, Mlp};
use modia_runtime::library::electrical::{
    Capacitor, ConstantVoltage, Ground, Inductor, Pin, Resistor,
};
use modia_runtime::{CheckpointMse, Method, Model, Options, Simulation, Wrt, model};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

fn tight() -> Options {
    Options::default().rtol(1e-11).atol(1e-13)
}

model! {
    /// A rod of length `L` in `N` cells, its ends held at 0: the heat
    /// flows `Q` through the faces, the cells' capacities `C`.
    pub model HeatRod {
        const N = 50;
        param len = 1.0, a = 0.01;
        param h = len / N;
        param C[N] = h, G[N + 1] = a / h;
        var T[N](init = 0.0), Q[N + 1];
        equations {
            Q[1] = 2 * G[1] * (0.0 - T[1]);
            for i in 2..=N {
                Q[i] = G[i] * (T[i - 1] - T[i]);
            }
            Q[N + 1] = 2 * G[N + 1] * (T[N] - 0.0);
            C .* der(T) = Q[1:N] - Q[2:N + 1];
        }
    }
}

/// The rod's temperature at `x` and `t` as the continuous series
/// (`modes` of (wave number, amplitude)), and as the `N`-cell
/// discretisation gives it: the same sines are its eigenvectors, with
/// eigenvalues -4a/h² sin²(kπh/2L) in place of -a(kπ/L)².
fn rod_series(modes: &[(f64, f64)], x: f64, t: f64, h: Option<f64>) -> f64 {
    let a = 0.01;
    modes
        .iter()
        .map(|&(k, c)| {
            let rate = match h {
                Some(h) => 4.0 * a / (h * h) * (k * PI * h / 2.0).sin().powi(2),
                None => a * (k * PI).powi(2),
            };
            c * (-rate * t).exp() * (k * PI * x).sin()
        })
        .sum()
}

#[test]
fn the_heat_rod_follows_its_eigen_series() {
    let n = 50;
    let h = 1.0 / n as f64;
    let modes = [(1.0, 1.0), (3.0, 0.5)];
    let mut sim = Simulation::new(HeatRod);
    for i in 1..=n {
        let x = (i as f64 - 0.5) * h;
        sim.set_init(&format!("T[{i}]"), rod_series(&modes, x, 0.0, None))
            .unwrap();
    }
    assert_eq!(HeatRod::STATES.len(), n);
    let t1 = 5.0;
    let sol = sim.simulate(0.0, t1, &tight()).unwrap();
    let mut discretisation: f64 = 0.0;
    for i in 1..=n {
        let x = (i as f64 - 0.5) * h;
        let simulated = sol.at(&format!("T[{i}]"), t1).unwrap();
        let discrete = rod_series(&modes, x, t1, Some(h));
        let continuous = rod_series(&modes, x, t1, None);
        // The discrete system exactly, to the solver's tolerance ...
        assert!(
            (simulated - discrete).abs() < 1e-8,
            "T[{i}]: {simulated} vs {discrete}"
        );
        // ... and the rod to the discretisation's own accuracy.
        let accuracy = (discrete - continuous).abs();
        discretisation = discretisation.max(accuracy);
        assert!((simulated - continuous).abs() <= accuracy + 1e-8, "T[{i}]");
    }
    // Second order in h: about (kπh)²/12 of the decay exponent.
    assert!(
        discretisation > 1e-6 && discretisation < 2e-3,
        "{discretisation}"
    );
    // The flows are named as Modelica names elements.
    assert!(sol.get("Q[51]").is_some() && sol.get("Q[52]").is_none());
}

model! {
    /// N sections of R in series with L, C to ground, from arrays.
    pub model ArrayLadder {
        const N = 20;
        V: ConstantVoltage(V = 1.0); ground: Ground;
        R: [Resistor(R = 0.5); N];
        L: [Inductor(L = 0.1, i(init = 0.0)); N];
        C: [Capacitor(C = 0.2, v(init = 0.0)); N];
        equations {
            connect(V.p, R[1].p); connect(V.n, ground.p);
            for k in 1..=N {
                connect(R[k].n, L[k].p); connect(L[k].n, C[k].p); connect(C[k].n, ground.p);
                if k < N { connect(L[k].n, R[k + 1].p); }
            }
        }
    }

    /// The same ladder written out by hand.
    pub model ScalarLadder {
        V: ConstantVoltage(V = 1.0); ground: Ground;
        R1: Resistor(R = 0.5); R2: Resistor(R = 0.5); R3: Resistor(R = 0.5); R4: Resistor(R = 0.5); R5: Resistor(R = 0.5); R6: Resistor(R = 0.5); R7: Resistor(R = 0.5); R8: Resistor(R = 0.5); R9: Resistor(R = 0.5); R10: Resistor(R = 0.5);
        R11: Resistor(R = 0.5); R12: Resistor(R = 0.5); R13: Resistor(R = 0.5); R14: Resistor(R = 0.5); R15: Resistor(R = 0.5); R16: Resistor(R = 0.5); R17: Resistor(R = 0.5); R18: Resistor(R = 0.5); R19: Resistor(R = 0.5); R20: Resistor(R = 0.5);
        L1: Inductor(L = 0.1, i(init = 0.0)); L2: Inductor(L = 0.1, i(init = 0.0)); L3: Inductor(L = 0.1, i(init = 0.0)); L4: Inductor(L = 0.1, i(init = 0.0));
        L5: Inductor(L = 0.1, i(init = 0.0)); L6: Inductor(L = 0.1, i(init = 0.0)); L7: Inductor(L = 0.1, i(init = 0.0)); L8: Inductor(L = 0.1, i(init = 0.0));
        L9: Inductor(L = 0.1, i(init = 0.0)); L10: Inductor(L = 0.1, i(init = 0.0)); L11: Inductor(L = 0.1, i(init = 0.0)); L12: Inductor(L = 0.1, i(init = 0.0));
        L13: Inductor(L = 0.1, i(init = 0.0)); L14: Inductor(L = 0.1, i(init = 0.0)); L15: Inductor(L = 0.1, i(init = 0.0)); L16: Inductor(L = 0.1, i(init = 0.0));
        L17: Inductor(L = 0.1, i(init = 0.0)); L18: Inductor(L = 0.1, i(init = 0.0)); L19: Inductor(L = 0.1, i(init = 0.0)); L20: Inductor(L = 0.1, i(init = 0.0));
        C1: Capacitor(C = 0.2, v(init = 0.0)); C2: Capacitor(C = 0.2, v(init = 0.0)); C3: Capacitor(C = 0.2, v(init = 0.0)); C4: Capacitor(C = 0.2, v(init = 0.0));
        C5: Capacitor(C = 0.2, v(init = 0.0)); C6: Capacitor(C = 0.2, v(init = 0.0)); C7: Capacitor(C = 0.2, v(init = 0.0)); C8: Capacitor(C = 0.2, v(init = 0.0));
        C9: Capacitor(C = 0.2, v(init = 0.0)); C10: Capacitor(C = 0.2, v(init = 0.0)); C11: Capacitor(C = 0.2, v(init = 0.0)); C12: Capacitor(C = 0.2, v(init = 0.0));
        C13: Capacitor(C = 0.2, v(init = 0.0)); C14: Capacitor(C = 0.2, v(init = 0.0)); C15: Capacitor(C = 0.2, v(init = 0.0)); C16: Capacitor(C = 0.2, v(init = 0.0));
        C17: Capacitor(C = 0.2, v(init = 0.0)); C18: Capacitor(C = 0.2, v(init = 0.0)); C19: Capacitor(C = 0.2, v(init = 0.0)); C20: Capacitor(C = 0.2, v(init = 0.0));
        connect(V.p, R1.p); connect(V.n, ground.p);
        connect(R1.n, L1.p); connect(L1.n, C1.p); connect(C1.n, ground.p); connect(L1.n, R2.p);
        connect(R2.n, L2.p); connect(L2.n, C2.p); connect(C2.n, ground.p); connect(L2.n, R3.p);
        connect(R3.n, L3.p); connect(L3.n, C3.p); connect(C3.n, ground.p); connect(L3.n, R4.p);
        connect(R4.n, L4.p); connect(L4.n, C4.p); connect(C4.n, ground.p); connect(L4.n, R5.p);
        connect(R5.n, L5.p); connect(L5.n, C5.p); connect(C5.n, ground.p); connect(L5.n, R6.p);
        connect(R6.n, L6.p); connect(L6.n, C6.p); connect(C6.n, ground.p); connect(L6.n, R7.p);
        connect(R7.n, L7.p); connect(L7.n, C7.p); connect(C7.n, ground.p); connect(L7.n, R8.p);
        connect(R8.n, L8.p); connect(L8.n, C8.p); connect(C8.n, ground.p); connect(L8.n, R9.p);
        connect(R9.n, L9.p); connect(L9.n, C9.p); connect(C9.n, ground.p); connect(L9.n, R10.p);
        connect(R10.n, L10.p); connect(L10.n, C10.p); connect(C10.n, ground.p); connect(L10.n, R11.p);
        connect(R11.n, L11.p); connect(L11.n, C11.p); connect(C11.n, ground.p); connect(L11.n, R12.p);
        connect(R12.n, L12.p); connect(L12.n, C12.p); connect(C12.n, ground.p); connect(L12.n, R13.p);
        connect(R13.n, L13.p); connect(L13.n, C13.p); connect(C13.n, ground.p); connect(L13.n, R14.p);
        connect(R14.n, L14.p); connect(L14.n, C14.p); connect(C14.n, ground.p); connect(L14.n, R15.p);
        connect(R15.n, L15.p); connect(L15.n, C15.p); connect(C15.n, ground.p); connect(L15.n, R16.p);
        connect(R16.n, L16.p); connect(L16.n, C16.p); connect(C16.n, ground.p); connect(L16.n, R17.p);
        connect(R17.n, L17.p); connect(L17.n, C17.p); connect(C17.n, ground.p); connect(L17.n, R18.p);
        connect(R18.n, L18.p); connect(L18.n, C18.p); connect(C18.n, ground.p); connect(L18.n, R19.p);
        connect(R19.n, L19.p); connect(L19.n, C19.p); connect(C19.n, ground.p); connect(L19.n, R20.p);
        connect(R20.n, L20.p); connect(L20.n, C20.p); connect(C20.n, ground.p);
    }
}

/// `exp(m)` by scaling and squaring of a Taylor series.
fn expm(m: &DMatrix<f64>) -> DMatrix<f64> {
    let norm = m.abs().row_sum().max();
    let squarings = (norm.max(1.0).log2().ceil() as i32 + 4).max(0);
    let scaled = m / 2f64.powi(squarings);
    let n = m.nrows();
    let mut sum = DMatrix::identity(n, n);
    let mut term = DMatrix::identity(n, n);
    for k in 1..30 {
        term = &term * &scaled / k as f64;
        sum += &term;
    }
    for _ in 0..squarings {
        sum = &sum * &sum;
    }
    sum
}

#[test]
fn the_ladder_from_arrays_is_the_scalar_ladder_and_the_matrix_exponential() {
    let n = 20;
    let t1 = 3.0;
    let arrays = Simulation::new(ArrayLadder)
        .simulate(0.0, t1, &tight())
        .unwrap();
    let scalar = Simulation::new(ScalarLadder)
        .simulate(0.0, t1, &tight())
        .unwrap();
    assert_eq!(ArrayLadder::STATES.len(), 2 * n);
    // x = (i_1, v_1, ..., i_n, v_n): L i_k' = v_{k-1} - R i_k - v_k, C v_k' = i_k - i_{k+1}.
    let (r, l, c) = (0.5, 0.1, 0.2);
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DVector::zeros(2 * n);
    for k in 0..n {
        let (i, v) = (2 * k, 2 * k + 1);
        a[(i, i)] = -r / l;
        a[(i, v)] = -1.0 / l;
        if k > 0 {
            a[(i, v - 2)] = 1.0 / l;
        } else {
            b[i] = 1.0 / l;
        }
        a[(v, i)] = 1.0 / c;
        if k + 1 < n {
            a[(v, i + 2)] = -1.0 / c;
        }
    }
    // x(t) = A⁻¹ (e^{At} - I) b from rest.
    let e = expm(&(&a * t1));
    let exact = a
        .clone()
        .lu()
        .solve(&((e - DMatrix::identity(2 * n, 2 * n)) * b))
        .unwrap();
    for k in 1..=n {
        for (name, scalar_name, x) in [
            (format!("C[{k}].v"), format!("C{k}.v"), exact[2 * k - 1]),
            (format!("L[{k}].i"), format!("L{k}.i"), exact[2 * k - 2]),
        ] {
            let from_arrays = arrays.at(&name, t1).unwrap();
            let by_hand = scalar.at(&scalar_name, t1).unwrap();
            assert!(
                (from_arrays - by_hand).abs() < 1e-12,
                "{name}: {from_arrays} vs {by_hand}"
            );
            assert!(
                (from_arrays - x).abs() < 1e-9,
                "{name}: {from_arrays} vs {x}"
            );
        }
    }
}

model! {
    /// A cell as an RC equivalent circuit: open-circuit voltage `E`, series
    /// resistance `R0` and a polarisation pair `R1 ∥ C1`; `i` is the
    /// discharge current (out of `p`).
    pub model Cell {
        p: Pin; n: Pin;
        param E = 3.7, R0 = 0.01, R1 = 0.02, C1 = 100.0;
        var v, i, v1(init = 0.0);
        equations {
            v = p.v - n.v; i = n.i; p.i + n.i = 0;
            C1 * der(v1) = i - v1 / R1;
            v = E - R0 * i - v1;
        }
    }

    /// `N` cells in series, their voltages and polarisation resistances
    /// as arrays handed to the cells element by element.
    pub model Stack {
        const N = 10;
        p: Pin; n: Pin;
        param E[N] = 3.6, R1[N] = 0.02;
        cell: [Cell(E = E, R1 = R1, C1 = 100.0); N];
        equations {
            connect(n, cell[1].n);
            for k in 1..=N - 1 { connect(cell[k].p, cell[k + 1].n); }
            connect(cell[N].p, p);
        }
    }

    /// Ten cells on a load, the first cell worn (a larger `R0`).
    pub model Pack {
        s: Stack(E = [3.60, 3.61, 3.62, 3.63, 3.64, 3.65, 3.66, 3.67, 3.68, 3.69],
                 R1 = [0.020, 0.021, 0.022, 0.023, 0.024, 0.025, 0.026, 0.027, 0.028, 0.029],
                 cell[1](R0 = 0.05));
        load: Resistor(R = 2.0); ground: Ground;
        connect(s.n, ground.p, load.n);
        connect(s.p, load.p);
    }

    /// Four cells of the same stack: its constant overridden.
    pub model SmallPack {
        s: Stack(N = 4, E = 3.7);
        load: Resistor(R = 1.0); ground: Ground;
        connect(s.n, ground.p, load.n);
        connect(s.p, load.p);
    }
}

/// The pack's ODE by hand: one current `I = (ΣE - Σv1) / (R_load + ΣR0)`
/// through every cell, `C1 v1_k' = I - v1_k / R1_k`; RK4 with step `dt`.
fn pack_by_hand(e: &[f64], r0: &[f64], r1: &[f64], load: f64, t1: f64) -> Vec<f64> {
    let current = |v1: &[f64]| {
        (e.iter().sum::<f64>() - v1.iter().sum::<f64>()) / (load + r0.iter().sum::<f64>())
    };
    let rate = |v1: &[f64]| -> Vec<f64> {
        let i = current(v1);
        v1.iter()
            .zip(r1)
            .map(|(v, r)| (i - v / r) / 100.0)
            .collect()
    };
    let dt = 1e-3;
    let mut v1 = vec![0.0; e.len()];
    for _ in 0..(t1 / dt).round() as usize {
        let step = |v: &[f64], k: &[f64], h: f64| -> Vec<f64> {
            v.iter().zip(k).map(|(v, k)| v + h * k).collect()
        };
        let k1 = rate(&v1);
        let k2 = rate(&step(&v1, &k1, dt / 2.0));
        let k3 = rate(&step(&v1, &k2, dt / 2.0));
        let k4 = rate(&step(&v1, &k3, dt));
        for j in 0..v1.len() {
            v1[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    v1
}

#[test]
fn a_pack_of_cell_arrays_is_its_hand_written_ode() {
    let t1 = 5.0;
    let sol = Simulation::new(Pack).simulate(0.0, t1, &tight()).unwrap();
    let e: Vec<f64> = (0..10).map(|k| 3.60 + 0.01 * k as f64).collect();
    let r1: Vec<f64> = (0..10).map(|k| 0.020 + 0.001 * k as f64).collect();
    let mut r0 = vec![0.01; 10];
    r0[0] = 0.05;
    let v1 = pack_by_hand(&e, &r0, &r1, 2.0, t1);
    for k in 1..=10 {
        let simulated = sol.at(&format!("s.cell[{k}].v1"), t1).unwrap();
        assert!(
            (simulated - v1[k - 1]).abs() < 1e-9,
            "cell {k}: {simulated} vs {}",
            v1[k - 1]
        );
    }
    let current = (e.iter().sum::<f64>() - v1.iter().sum::<f64>()) / (2.0 + r0.iter().sum::<f64>());
    assert!((sol.at("load.i", t1).unwrap() - current).abs() < 1e-9);

    // `Stack(N = 4)`: four cells, the fill `E = 3.7` in each.
    let small = Simulation::new(SmallPack)
        .simulate(0.0, t1, &tight())
        .unwrap();
    let v1 = pack_by_hand(&[3.7; 4], &[0.01; 4], &[0.02; 4], 1.0, t1);
    for k in 1..=4 {
        let simulated = small.at(&format!("s.cell[{k}].v1"), t1).unwrap();
        assert!((simulated - v1[k - 1]).abs() < 1e-9, "cell {k}");
    }
    assert!(small.get("s.cell[5].v1").is_none());
    assert_eq!(SmallPack::STATES.len(), 4);
}

#[test]
fn elements_are_named_as_in_modelica() {
    assert!(Pack::PARAMETERS.contains(&"s.E[3]"));
    assert!(Pack::PARAMETERS.contains(&"s.cell[3].R0"));
    let mut sim = Simulation::new(Pack);
    sim.set("s.E[2]", 4.0).unwrap();
    let p = sim.parameters();
    let at = |name: &str| Pack::PARAMETERS.iter().position(|n| *n == name).unwrap();
    assert_eq!(p[at("s.E[2]")], 4.0);
    // The cell's parameter follows the stack's array element.
    assert_eq!(p[at("s.cell[2].E")], 4.0);
    assert_eq!(p[at("s.cell[1].R0")], 0.05);
    let err = sim.set("s.E[11]", 1.0).unwrap_err().to_string();
    assert!(
        err.starts_with("unknown parameter `s.E[11]`; valid parameter names: "),
        "{err}"
    );
    assert!(err.contains(" s.E[10], "), "{err}");
    let sol = sim.simulate(0.0, 0.1, &tight()).unwrap();
    assert_eq!(sol["s.cell[3].v1"].len(), sol.len());
    let err = sol.at("s.cell[11].v1", 0.1).unwrap_err().to_string();
    assert!(
        err.contains("unknown variable `s.cell[11].v1`") && err.contains("s.cell[10].v1"),
        "{err}"
    );
}

model! {
    /// Four cells in a row, cooled by a law of all their temperatures that
    /// a slot takes over: its inputs are the whole array.
    pub model CooledRow {
        const N = 4;
        param G = 0.5, h = 0.2;
        var T[N](init = [1.0, 0.8, 0.6, 0.4]), q;
        equations {
            #[replace_with_ann(cooling, inputs = [T[1:N]])]
            q = h * sum(T);
            for i in 1..=N {
                if i == 1 { der(T[i]) = G * (0.0 - T[i]) - q; }
                else { der(T[i]) = G * (T[i - 1] - T[i]) - q; }
            }
        }
    }
}

#[test]
fn a_slot_on_an_array_has_one_input_per_element_and_its_weight_gradient_is_right() {
    let slot = *CooledRow.structure().slot("cooling").unwrap();
    assert_eq!(slot.inputs, ["T[1]", "T[2]", "T[3]", "T[4]"]);
    let net = Mlp::new(&[4, 3, 1], &[Activation::Tanh, Activation::Identity])
        .unwrap()
        .with_seed(3);
    let mut sim = Simulation::with_slots(CooledRow, (net,)).unwrap();
    let n = CooledRow::PARAMETERS.len();
    let weights = sim.weights().to_vec();
    assert_eq!(weights.len(), 4 * 3 + 3 + 3 + 1);
    let loss = CheckpointMse::new(
        &["T[1]", "T[4]"],
        vec![0.5, 1.0, 2.0],
        vec![vec![0.5, 0.2]; 3],
    )
    .unwrap();
    let opts = Options::default().rtol(1e-11).atol(1e-13);
    let wrt = Wrt::param_range(n..n + weights.len());
    let value_at = |sim: &Simulation<CooledRow, (Mlp,)>| {
        let prob = sim.problem(0.0, 2.0, &opts).unwrap();
        prob.gradient(&loss, &Wrt::params(&["G"]), Method::Forward { width: 1 })
            .unwrap()
            .value
    };
    let gradient = sim
        .problem(0.0, 2.0, &opts)
        .unwrap()
        .gradient(&loss, &wrt, Method::Adjoint)
        .unwrap()
        .gradient;
    let scale = gradient.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    assert!(scale > 1e-6, "{gradient:?}");
    let eps = 1e-4;
    for j in 0..weights.len() {
        let mut w = weights.clone();
        w[j] += eps;
        sim.set_weights(&w).unwrap();
        let up = value_at(&sim);
        w[j] -= 2.0 * eps;
        sim.set_weights(&w).unwrap();
        let down = value_at(&sim);
        let fd = (up - down) / (2.0 * eps);
        assert!(
            (gradient[j] - fd).abs() <= 1e-5 * scale,
            "weight {j}: adjoint {}, finite differences {fd}",
            gradient[j]
        );
    }
}

model! {
    /// Three balls dropped from the heights `h0`, each bouncing off the
    /// floor by its own `when` clause of one for-equation.
    pub model Balls {
        const N = 3;
        param g = 9.81, e = 0.8, h0[N] = [1.0, 2.0, 0.5];
        var h[N](init = h0), v[N](init = 0.0);
        equations {
            for i in 1..=N {
                der(h[i]) = v[i];
                der(v[i]) = -g;
                when h[i] < 0 { reinit(v[i], -e * pre(v[i])); }
            }
        }
    }
}

/// Each ball's first impact is at `sqrt(2 h0 / g)` with the speed
/// `sqrt(2 g h0)`, and leaves the floor at `e` times that speed; the
/// clauses are one per ball, named by their elements.
#[test]
fn a_when_in_a_for_equation_bounces_each_ball_on_its_own() {
    let (g, e, h0): (f64, f64, [f64; 3]) = (9.81, 0.8, [1.0, 2.0, 0.5]);
    let texts: Vec<&str> = Balls::EVENTS.whens.iter().map(|w| w.text).collect();
    assert_eq!(texts, ["h[1] < 0", "h[2] < 0", "h[3] < 0"]);
    let sol = Simulation::new(Balls)
        .simulate(0.0, 0.8, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    for (k, h0) in h0.iter().enumerate() {
        let i = k + 1;
        let fired = format!("h[{i}] < 0");
        let first = sol
            .events()
            .iter()
            .find(|ev| ev.fired == [fired.as_str()])
            .unwrap_or_else(|| panic!("ball {i} never bounced: {:?}", sol.events()));
        let t = (2.0 * h0 / g).sqrt();
        assert!((first.t - t).abs() < 1e-9, "ball {i}: {} vs {t}", first.t);
        let v = Balls::STATES
            .iter()
            .position(|n| *n == format!("v[{i}]"))
            .unwrap();
        let speed = (2.0 * g * h0).sqrt();
        assert!((first.left[v] + speed).abs() < 1e-9, "ball {i} lands");
        assert!(
            (first.right[v] - e * speed).abs() < 1e-9,
            "ball {i} rebounds"
        );
    }
}

model! {
    /// A linear system in state-space form: `*` of a matrix is the matrix
    /// product, `.*` stays element by element.
    pub model StateSpace {
        param A[3, 3] = [[-1.0, 0.5, 0.0], [0.2, -2.0, 1.0], [0.0, 0.3, -0.5]];
        param C[2, 3] = [[1.0, 0.0, 1.0], [0.0, 2.0, 0.0]], D[2] = [0.5, 0.0];
        var x[3](init = [1.0, -1.0, 2.0]), y[2], u, energy;
        equations {
            der(x) = A * x;
            u = sin(time);
            y = C * x + D * u;
            energy = sum(x .* x);
        }
    }
}

/// `x(t) = exp(A t) x0` and `y = C x + D u` against the matrix exponential.
#[test]
fn a_matrix_times_the_state_is_the_matrix_exponential() {
    let a = DMatrix::from_row_slice(3, 3, &[-1.0, 0.5, 0.0, 0.2, -2.0, 1.0, 0.0, 0.3, -0.5]);
    let c = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 2.0, 0.0]);
    let d = DVector::from_row_slice(&[0.5, 0.0]);
    let x0 = DVector::from_row_slice(&[1.0, -1.0, 2.0]);
    let sol = Simulation::new(StateSpace)
        .simulate(0.0, 2.0, &tight())
        .unwrap();
    for t in [0.5, 1.0, 2.0] {
        let x = expm(&(&a * t)) * &x0;
        let y = &c * &x + &d * t.sin();
        for (name, expected) in [("x", x.as_slice()), ("y", y.as_slice())] {
            for (i, e) in expected.iter().enumerate() {
                let got = sol.at(&format!("{name}[{}]", i + 1), t).unwrap();
                assert!(
                    (got - e).abs() < 1e-9,
                    "{name}[{}]({t}): {got} vs {e}",
                    i + 1
                );
            }
        }
        let energy = sol.at("energy", t).unwrap();
        assert!((energy - x.norm_squared()).abs() < 1e-9, "energy({t})");
    }
}
