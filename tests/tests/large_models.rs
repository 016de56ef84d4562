//! A model large enough that `derivatives` and `observe` are generated as a
//! sequence of separate functions (parts): an RC ladder of many sections from
//! the standard library, against a hand-written derivative of the same
//! circuit, and the same ladder with an ANN slot in the middle.

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};
use modia_runtime::{Model, Options, Simulation, model};

/// Sections of the ladder.
const N: usize = 80;

/// Section `k`'s resistance and capacitance (as in the models below).
fn r(k: usize) -> f64 {
    1.0 + 0.01 * k as f64
}
fn c(k: usize) -> f64 {
    1.0 - 0.005 * k as f64
}

model! {
    /// A capacitor with one variable more (twice its voltage).
    pub model TaggedCapacitor {
        extends Capacitor;
        var tag;
        equations { tag = 2 * v; }
    }
}

model! {
    /// A 1 V source driving N sections (R_k in series, C_k to ground).
    /// Every third and seventh capacitor carries a variable more, so the
    /// sections lie at irregular distances in the arrays: no run of its
    /// assignments moves by constant strides, its code stays straight and
    /// is split into parts (`ArrayLadder` below is rolled into loops).
    pub model Ladder {
        V: ConstantVoltage(V = 1.0); ground: Ground;
        R1: Resistor(R = 1.01); C1: Capacitor(C = 0.995);
        R2: Resistor(R = 1.02); C2: Capacitor(C = 0.99);
        R3: Resistor(R = 1.03); C3: TaggedCapacitor(C = 0.985);
        R4: Resistor(R = 1.04); C4: Capacitor(C = 0.98);
        R5: Resistor(R = 1.05); C5: Capacitor(C = 0.975);
        R6: Resistor(R = 1.06); C6: TaggedCapacitor(C = 0.97);
        R7: Resistor(R = 1.07); C7: TaggedCapacitor(C = 0.965);
        R8: Resistor(R = 1.08); C8: Capacitor(C = 0.96);
        R9: Resistor(R = 1.09); C9: TaggedCapacitor(C = 0.955);
        R10: Resistor(R = 1.1); C10: Capacitor(C = 0.95);
        R11: Resistor(R = 1.11); C11: Capacitor(C = 0.945);
        R12: Resistor(R = 1.12); C12: TaggedCapacitor(C = 0.94);
        R13: Resistor(R = 1.13); C13: Capacitor(C = 0.935);
        R14: Resistor(R = 1.1400000000000001); C14: TaggedCapacitor(C = 0.9299999999999999);
        R15: Resistor(R = 1.15); C15: TaggedCapacitor(C = 0.925);
        R16: Resistor(R = 1.16); C16: Capacitor(C = 0.92);
        R17: Resistor(R = 1.17); C17: Capacitor(C = 0.915);
        R18: Resistor(R = 1.18); C18: TaggedCapacitor(C = 0.91);
        R19: Resistor(R = 1.19); C19: Capacitor(C = 0.905);
        R20: Resistor(R = 1.2); C20: Capacitor(C = 0.9);
        R21: Resistor(R = 1.21); C21: TaggedCapacitor(C = 0.895);
        R22: Resistor(R = 1.22); C22: Capacitor(C = 0.89);
        R23: Resistor(R = 1.23); C23: Capacitor(C = 0.885);
        R24: Resistor(R = 1.24); C24: TaggedCapacitor(C = 0.88);
        R25: Resistor(R = 1.25); C25: Capacitor(C = 0.875);
        R26: Resistor(R = 1.26); C26: Capacitor(C = 0.87);
        R27: Resistor(R = 1.27); C27: TaggedCapacitor(C = 0.865);
        R28: Resistor(R = 1.28); C28: TaggedCapacitor(C = 0.86);
        R29: Resistor(R = 1.29); C29: Capacitor(C = 0.855);
        R30: Resistor(R = 1.3); C30: TaggedCapacitor(C = 0.85);
        R31: Resistor(R = 1.31); C31: Capacitor(C = 0.845);
        R32: Resistor(R = 1.32); C32: Capacitor(C = 0.84);
        R33: Resistor(R = 1.33); C33: TaggedCapacitor(C = 0.835);
        R34: Resistor(R = 1.34); C34: Capacitor(C = 0.83);
        R35: Resistor(R = 1.35); C35: TaggedCapacitor(C = 0.825);
        R36: Resistor(R = 1.3599999999999999); C36: TaggedCapacitor(C = 0.8200000000000001);
        R37: Resistor(R = 1.37); C37: Capacitor(C = 0.815);
        R38: Resistor(R = 1.38); C38: Capacitor(C = 0.81);
        R39: Resistor(R = 1.3900000000000001); C39: TaggedCapacitor(C = 0.8049999999999999);
        R40: Resistor(R = 1.4); C40: Capacitor(C = 0.8);
        R41: Resistor(R = 1.4100000000000001); C41: Capacitor(C = 0.7949999999999999);
        R42: Resistor(R = 1.42); C42: TaggedCapacitor(C = 0.79);
        R43: Resistor(R = 1.43); C43: Capacitor(C = 0.785);
        R44: Resistor(R = 1.44); C44: Capacitor(C = 0.78);
        R45: Resistor(R = 1.45); C45: TaggedCapacitor(C = 0.775);
        R46: Resistor(R = 1.46); C46: Capacitor(C = 0.77);
        R47: Resistor(R = 1.47); C47: Capacitor(C = 0.765);
        R48: Resistor(R = 1.48); C48: TaggedCapacitor(C = 0.76);
        R49: Resistor(R = 1.49); C49: TaggedCapacitor(C = 0.755);
        R50: Resistor(R = 1.5); C50: Capacitor(C = 0.75);
        R51: Resistor(R = 1.51); C51: TaggedCapacitor(C = 0.745);
        R52: Resistor(R = 1.52); C52: Capacitor(C = 0.74);
        R53: Resistor(R = 1.53); C53: Capacitor(C = 0.735);
        R54: Resistor(R = 1.54); C54: TaggedCapacitor(C = 0.73);
        R55: Resistor(R = 1.55); C55: Capacitor(C = 0.725);
        R56: Resistor(R = 1.56); C56: TaggedCapacitor(C = 0.72);
        R57: Resistor(R = 1.57); C57: TaggedCapacitor(C = 0.715);
        R58: Resistor(R = 1.58); C58: Capacitor(C = 0.71);
        R59: Resistor(R = 1.5899999999999999); C59: Capacitor(C = 0.7050000000000001);
        R60: Resistor(R = 1.6); C60: TaggedCapacitor(C = 0.7);
        R61: Resistor(R = 1.6099999999999999); C61: Capacitor(C = 0.6950000000000001);
        R62: Resistor(R = 1.62); C62: Capacitor(C = 0.69);
        R63: Resistor(R = 1.63); C63: TaggedCapacitor(C = 0.685);
        R64: Resistor(R = 1.6400000000000001); C64: Capacitor(C = 0.6799999999999999);
        R65: Resistor(R = 1.65); C65: Capacitor(C = 0.675);
        R66: Resistor(R = 1.6600000000000001); C66: TaggedCapacitor(C = 0.6699999999999999);
        R67: Resistor(R = 1.67); C67: Capacitor(C = 0.665);
        R68: Resistor(R = 1.6800000000000002); C68: Capacitor(C = 0.6599999999999999);
        R69: Resistor(R = 1.69); C69: TaggedCapacitor(C = 0.655);
        R70: Resistor(R = 1.7000000000000002); C70: TaggedCapacitor(C = 0.6499999999999999);
        R71: Resistor(R = 1.71); C71: Capacitor(C = 0.645);
        R72: Resistor(R = 1.72); C72: TaggedCapacitor(C = 0.64);
        R73: Resistor(R = 1.73); C73: Capacitor(C = 0.635);
        R74: Resistor(R = 1.74); C74: Capacitor(C = 0.63);
        R75: Resistor(R = 1.75); C75: TaggedCapacitor(C = 0.625);
        R76: Resistor(R = 1.76); C76: Capacitor(C = 0.62);
        R77: Resistor(R = 1.77); C77: TaggedCapacitor(C = 0.615);
        R78: Resistor(R = 1.78); C78: TaggedCapacitor(C = 0.61);
        R79: Resistor(R = 1.79); C79: Capacitor(C = 0.605);
        R80: Resistor(R = 1.8); C80: Capacitor(C = 0.6);
        connect(V.n, ground.p); connect(V.p, R1.p);
        connect(R1.n, C1.p); connect(C1.n, ground.p); connect(R1.n, R2.p);
        connect(R2.n, C2.p); connect(C2.n, ground.p); connect(R2.n, R3.p);
        connect(R3.n, C3.p); connect(C3.n, ground.p); connect(R3.n, R4.p);
        connect(R4.n, C4.p); connect(C4.n, ground.p); connect(R4.n, R5.p);
        connect(R5.n, C5.p); connect(C5.n, ground.p); connect(R5.n, R6.p);
        connect(R6.n, C6.p); connect(C6.n, ground.p); connect(R6.n, R7.p);
        connect(R7.n, C7.p); connect(C7.n, ground.p); connect(R7.n, R8.p);
        connect(R8.n, C8.p); connect(C8.n, ground.p); connect(R8.n, R9.p);
        connect(R9.n, C9.p); connect(C9.n, ground.p); connect(R9.n, R10.p);
        connect(R10.n, C10.p); connect(C10.n, ground.p); connect(R10.n, R11.p);
        connect(R11.n, C11.p); connect(C11.n, ground.p); connect(R11.n, R12.p);
        connect(R12.n, C12.p); connect(C12.n, ground.p); connect(R12.n, R13.p);
        connect(R13.n, C13.p); connect(C13.n, ground.p); connect(R13.n, R14.p);
        connect(R14.n, C14.p); connect(C14.n, ground.p); connect(R14.n, R15.p);
        connect(R15.n, C15.p); connect(C15.n, ground.p); connect(R15.n, R16.p);
        connect(R16.n, C16.p); connect(C16.n, ground.p); connect(R16.n, R17.p);
        connect(R17.n, C17.p); connect(C17.n, ground.p); connect(R17.n, R18.p);
        connect(R18.n, C18.p); connect(C18.n, ground.p); connect(R18.n, R19.p);
        connect(R19.n, C19.p); connect(C19.n, ground.p); connect(R19.n, R20.p);
        connect(R20.n, C20.p); connect(C20.n, ground.p); connect(R20.n, R21.p);
        connect(R21.n, C21.p); connect(C21.n, ground.p); connect(R21.n, R22.p);
        connect(R22.n, C22.p); connect(C22.n, ground.p); connect(R22.n, R23.p);
        connect(R23.n, C23.p); connect(C23.n, ground.p); connect(R23.n, R24.p);
        connect(R24.n, C24.p); connect(C24.n, ground.p); connect(R24.n, R25.p);
        connect(R25.n, C25.p); connect(C25.n, ground.p); connect(R25.n, R26.p);
        connect(R26.n, C26.p); connect(C26.n, ground.p); connect(R26.n, R27.p);
        connect(R27.n, C27.p); connect(C27.n, ground.p); connect(R27.n, R28.p);
        connect(R28.n, C28.p); connect(C28.n, ground.p); connect(R28.n, R29.p);
        connect(R29.n, C29.p); connect(C29.n, ground.p); connect(R29.n, R30.p);
        connect(R30.n, C30.p); connect(C30.n, ground.p); connect(R30.n, R31.p);
        connect(R31.n, C31.p); connect(C31.n, ground.p); connect(R31.n, R32.p);
        connect(R32.n, C32.p); connect(C32.n, ground.p); connect(R32.n, R33.p);
        connect(R33.n, C33.p); connect(C33.n, ground.p); connect(R33.n, R34.p);
        connect(R34.n, C34.p); connect(C34.n, ground.p); connect(R34.n, R35.p);
        connect(R35.n, C35.p); connect(C35.n, ground.p); connect(R35.n, R36.p);
        connect(R36.n, C36.p); connect(C36.n, ground.p); connect(R36.n, R37.p);
        connect(R37.n, C37.p); connect(C37.n, ground.p); connect(R37.n, R38.p);
        connect(R38.n, C38.p); connect(C38.n, ground.p); connect(R38.n, R39.p);
        connect(R39.n, C39.p); connect(C39.n, ground.p); connect(R39.n, R40.p);
        connect(R40.n, C40.p); connect(C40.n, ground.p); connect(R40.n, R41.p);
        connect(R41.n, C41.p); connect(C41.n, ground.p); connect(R41.n, R42.p);
        connect(R42.n, C42.p); connect(C42.n, ground.p); connect(R42.n, R43.p);
        connect(R43.n, C43.p); connect(C43.n, ground.p); connect(R43.n, R44.p);
        connect(R44.n, C44.p); connect(C44.n, ground.p); connect(R44.n, R45.p);
        connect(R45.n, C45.p); connect(C45.n, ground.p); connect(R45.n, R46.p);
        connect(R46.n, C46.p); connect(C46.n, ground.p); connect(R46.n, R47.p);
        connect(R47.n, C47.p); connect(C47.n, ground.p); connect(R47.n, R48.p);
        connect(R48.n, C48.p); connect(C48.n, ground.p); connect(R48.n, R49.p);
        connect(R49.n, C49.p); connect(C49.n, ground.p); connect(R49.n, R50.p);
        connect(R50.n, C50.p); connect(C50.n, ground.p); connect(R50.n, R51.p);
        connect(R51.n, C51.p); connect(C51.n, ground.p); connect(R51.n, R52.p);
        connect(R52.n, C52.p); connect(C52.n, ground.p); connect(R52.n, R53.p);
        connect(R53.n, C53.p); connect(C53.n, ground.p); connect(R53.n, R54.p);
        connect(R54.n, C54.p); connect(C54.n, ground.p); connect(R54.n, R55.p);
        connect(R55.n, C55.p); connect(C55.n, ground.p); connect(R55.n, R56.p);
        connect(R56.n, C56.p); connect(C56.n, ground.p); connect(R56.n, R57.p);
        connect(R57.n, C57.p); connect(C57.n, ground.p); connect(R57.n, R58.p);
        connect(R58.n, C58.p); connect(C58.n, ground.p); connect(R58.n, R59.p);
        connect(R59.n, C59.p); connect(C59.n, ground.p); connect(R59.n, R60.p);
        connect(R60.n, C60.p); connect(C60.n, ground.p); connect(R60.n, R61.p);
        connect(R61.n, C61.p); connect(C61.n, ground.p); connect(R61.n, R62.p);
        connect(R62.n, C62.p); connect(C62.n, ground.p); connect(R62.n, R63.p);
        connect(R63.n, C63.p); connect(C63.n, ground.p); connect(R63.n, R64.p);
        connect(R64.n, C64.p); connect(C64.n, ground.p); connect(R64.n, R65.p);
        connect(R65.n, C65.p); connect(C65.n, ground.p); connect(R65.n, R66.p);
        connect(R66.n, C66.p); connect(C66.n, ground.p); connect(R66.n, R67.p);
        connect(R67.n, C67.p); connect(C67.n, ground.p); connect(R67.n, R68.p);
        connect(R68.n, C68.p); connect(C68.n, ground.p); connect(R68.n, R69.p);
        connect(R69.n, C69.p); connect(C69.n, ground.p); connect(R69.n, R70.p);
        connect(R70.n, C70.p); connect(C70.n, ground.p); connect(R70.n, R71.p);
        connect(R71.n, C71.p); connect(C71.n, ground.p); connect(R71.n, R72.p);
        connect(R72.n, C72.p); connect(C72.n, ground.p); connect(R72.n, R73.p);
        connect(R73.n, C73.p); connect(C73.n, ground.p); connect(R73.n, R74.p);
        connect(R74.n, C74.p); connect(C74.n, ground.p); connect(R74.n, R75.p);
        connect(R75.n, C75.p); connect(C75.n, ground.p); connect(R75.n, R76.p);
        connect(R76.n, C76.p); connect(C76.n, ground.p); connect(R76.n, R77.p);
        connect(R77.n, C77.p); connect(C77.n, ground.p); connect(R77.n, R78.p);
        connect(R78.n, C78.p); connect(C78.n, ground.p); connect(R78.n, R79.p);
        connect(R79.n, C79.p); connect(C79.n, ground.p); connect(R79.n, R80.p);
        connect(R80.n, C80.p); connect(C80.n, ground.p);
    }
}

model! {
    /// The ladder, extended by a slot that reads it in the middle.
    pub model ProbedLadder {
        extends Ladder;
        // `r0` (1 Ohm) makes the current a voltage: V plus A is a unit error.
        param r0(unit = "Ohm") = 1.0;
        var w, z(init = 0.0);
        equations {
            #[replace_with_ann(probe)]
            w = 2 * C40.v + r0 * R41.i;
            der(z) = w - z;
        }
    }
}

model! {
    /// The ladder of [`Ladder`], written with arrays: its straight-line
    /// code is rolled into loops again.
    pub model ArrayLadder {
        const N = 80;
        param Rs[N] = [
            1.01, 1.02, 1.03, 1.04, 1.05, 1.06, 1.07, 1.08,
            1.09, 1.1, 1.11, 1.12, 1.13, 1.1400000000000001, 1.15, 1.16,
            1.17, 1.18, 1.19, 1.2, 1.21, 1.22, 1.23, 1.24,
            1.25, 1.26, 1.27, 1.28, 1.29, 1.3, 1.31, 1.32,
            1.33, 1.34, 1.35, 1.3599999999999999, 1.37, 1.38, 1.3900000000000001, 1.4,
            1.4100000000000001, 1.42, 1.43, 1.44, 1.45, 1.46, 1.47, 1.48,
            1.49, 1.5, 1.51, 1.52, 1.53, 1.54, 1.55, 1.56,
            1.57, 1.58, 1.5899999999999999, 1.6, 1.6099999999999999, 1.62, 1.63, 1.6400000000000001,
            1.65, 1.6600000000000001, 1.67, 1.6800000000000002, 1.69, 1.7000000000000002, 1.71, 1.72,
            1.73, 1.74, 1.75, 1.76, 1.77, 1.78, 1.79, 1.8,
        ];
        param Cs[N] = [
            0.995, 0.99, 0.985, 0.98, 0.975, 0.97, 0.965, 0.96,
            0.955, 0.95, 0.945, 0.94, 0.935, 0.9299999999999999, 0.925, 0.92,
            0.915, 0.91, 0.905, 0.9, 0.895, 0.89, 0.885, 0.88,
            0.875, 0.87, 0.865, 0.86, 0.855, 0.85, 0.845, 0.84,
            0.835, 0.83, 0.825, 0.8200000000000001, 0.815, 0.81, 0.8049999999999999, 0.8,
            0.7949999999999999, 0.79, 0.785, 0.78, 0.775, 0.77, 0.765, 0.76,
            0.755, 0.75, 0.745, 0.74, 0.735, 0.73, 0.725, 0.72,
            0.715, 0.71, 0.7050000000000001, 0.7, 0.6950000000000001, 0.69, 0.685, 0.6799999999999999,
            0.675, 0.6699999999999999, 0.665, 0.6599999999999999, 0.655, 0.6499999999999999, 0.645, 0.64,
            0.635, 0.63, 0.625, 0.62, 0.615, 0.61, 0.605, 0.6,
        ];
        V: ConstantVoltage(V = 1.0); ground: Ground;
        R: [Resistor(R = Rs); N]; C: [Capacitor(C = Cs); N];
        equations {
            connect(V.n, ground.p); connect(V.p, R[1].p);
            for k in 1..=N {
                connect(R[k].n, C[k].p); connect(C[k].n, ground.p);
                if k < N { connect(R[k].n, R[k + 1].p); }
            }
        }
    }
}

model! {
    /// The array ladder with the slot of [`ProbedLadder`] in the middle.
    pub model ArrayProbedLadder {
        extends ArrayLadder;
        param r0(unit = "Ohm") = 1.0;
        var w, z(init = 0.0);
        equations {
            #[replace_with_ann(probe)]
            w = 2 * C[40].v + r0 * R[41].i;
            der(z) = w - z;
        }
    }
}

/// The capacitor voltages' derivatives, written by hand.
fn exact_derivatives(v: &[f64]) -> Vec<f64> {
    // Current through R_k, from node k - 1 (the source for k = 1) to node k.
    let current = |k: usize| {
        let before = if k == 1 { 1.0 } else { v[k - 2] };
        (before - v[k - 1]) / r(k)
    };
    (1..=N)
        .map(|k| {
            let next = if k < N { current(k + 1) } else { 0.0 };
            (current(k) - next) / c(k)
        })
        .collect()
}

/// The voltages `C1.v`, ..., `CN.v` in `Ladder::STATES` order.
fn voltage_states() -> Vec<usize> {
    (1..=N)
        .map(|k| {
            let name = format!("C{k}.v");
            Ladder::STATES.iter().position(|s| *s == name).unwrap()
        })
        .collect()
}

fn parameters<M: Model>(model: &M) -> Vec<f64> {
    let mut p = vec![0.0; M::PARAMETERS.len()];
    model.resolve_parameters(&vec![None; p.len()], &mut p);
    p
}

#[test]
fn the_large_functions_are_split_into_parts() {
    for part in [
        "fn derivatives_part_2",
        "fn observe_part_2",
        "fn observe_aliases_1",
    ] {
        assert!(
            Ladder::SOURCE.contains(part),
            "no `{part}` in\n{}",
            Ladder::SOURCE
        );
    }
    assert!(ProbedLadder::SOURCE.contains("slots.eval(0"));
}

#[test]
fn split_derivatives_and_outputs_are_the_circuits() {
    assert_eq!(Ladder::STATES.len(), N);
    let at = voltage_states();
    let p = parameters(&Ladder);
    let v: Vec<f64> = (1..=N).map(|k| (0.37 * k as f64).sin()).collect();
    let mut x = vec![0.0; N];
    for k in 0..N {
        x[at[k]] = v[k];
    }
    let mut ders = vec![0.0; N];
    Ladder.derivatives(0.0, &x, &p, &(), &mut ders).unwrap();
    let exact = exact_derivatives(&v);
    let mut out = vec![0.0; Ladder::VARIABLES.len()];
    Ladder.observe(0.0, &x, &p, &(), &mut out).unwrap();
    let signal = |name: &str| {
        let k = Ladder::VARIABLES.iter().position(|s| *s == name);
        out[k.unwrap_or_else(|| panic!("no {name}"))]
    };
    for k in 1..=N {
        let d = ders[at[k - 1]];
        assert!(
            (d - exact[k - 1]).abs() < 1e-12,
            "der(C{k}.v) = {d}, not {}",
            exact[k - 1]
        );
        assert_eq!(signal(&format!("der(C{k}.v)")), d);
        assert_eq!(signal(&format!("C{k}.v")), v[k - 1]);
        // An alias of the capacitor's voltage, and the current into the node.
        assert_eq!(signal(&format!("R{k}.n.v")), v[k - 1]);
        let before = if k == 1 { 1.0 } else { v[k - 2] };
        let i = (before - v[k - 1]) / r(k);
        assert!((signal(&format!("R{k}.i")) - i).abs() < 1e-12, "R{k}.i");
    }
}

#[test]
fn the_split_ladder_simulates_as_its_hand_written_equations() {
    let sol = Simulation::new(Ladder)
        .simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))
        .unwrap();
    // The same circuit by the classical Runge-Kutta method, finely stepped.
    let mut v = vec![0.0; N];
    let h = 1e-3;
    for _ in 0..2000 {
        let k1 = exact_derivatives(&v);
        let step = |k: &[f64], f: f64| -> Vec<f64> {
            v.iter().zip(k).map(|(v, k)| v + f * h * k).collect()
        };
        let k2 = exact_derivatives(&step(&k1, 0.5));
        let k3 = exact_derivatives(&step(&k2, 0.5));
        let k4 = exact_derivatives(&step(&k3, 1.0));
        for i in 0..N {
            v[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    for k in [1, 2, 10, 40, N] {
        let got = sol.at(&format!("C{k}.v"), 2.0).unwrap();
        assert!(
            (got - v[k - 1]).abs() < 1e-8,
            "C{k}.v(2) = {got}, not {}",
            v[k - 1]
        );
    }
}

/// Asserts that the slot `probe` of `m`, a probed ladder whose capacitor
/// voltages `voltage(k)` names, runs its physics (`w = 2·C40.v + r0·R41.i`,
/// `der(z) = w − z`) in `derivatives` and `observe`; returns the state it
/// checked at.
fn check_probe_physics<M: Model>(m: &M, voltage: impl Fn(usize) -> String) -> Vec<f64> {
    let p = parameters(m);
    let x: Vec<f64> = (0..M::STATES.len())
        .map(|k| (0.61 * k as f64).cos())
        .collect();
    let value = |names: &[&str], values: &[f64], name: &str| {
        values[names.iter().position(|s| *s == name).unwrap()]
    };
    let mut ders = vec![0.0; x.len()];
    m.derivatives(0.5, &x, &p, &(), &mut ders).unwrap();
    let mut out = vec![0.0; M::VARIABLES.len()];
    m.observe(0.5, &x, &p, &(), &mut out).unwrap();
    let (states, vars) = (M::STATES, M::VARIABLES);
    let (v40, v41) = (
        value(states, &x, &voltage(40)),
        value(states, &x, &voltage(41)),
    );
    let w = 2.0 * v40 + (v40 - v41) / r(41);
    assert!((value(vars, &out, "w") - w).abs() < 1e-12);
    let der_z = value(states, &ders, "z");
    assert!((der_z - (w - value(states, &x, "z"))).abs() < 1e-12);
    assert_eq!(value(vars, &out, "der(z)"), der_z);
    x
}

/// A small network for the slot `probe` of `m`.
fn probe_net<M: Model>(m: &M) -> modia_runtime::ann::Mlp {
    let inputs = m.structure().slot("probe").unwrap().inputs.len();
    modia_runtime::ann::Mlp::new(
        &[inputs, 3, 1],
        &[
            modia_runtime::ann::Activation::Tanh,
            modia_runtime::ann::Activation::Identity,
        ],
    )
    .unwrap()
}

#[test]
fn a_slot_in_a_split_model_is_its_physics() {
    check_probe_physics(&ProbedLadder, |k| format!("C{k}.v"));
}

/// The generated reverse sweep of every model of this file, split or
/// rolled, equals the dual-number vector–Jacobian product to 1e-12 at
/// random points.
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    let net = probe_net(&ProbedLadder);
    // The reverse sweep is split into parts as `derivatives` is.
    assert!(Ladder::SOURCE.contains("fn derivatives_vjp_part_2"));
    vjp_check::check(&Ladder, &(), 1);
    vjp_check::check(&ProbedLadder, &(), 2);
    vjp_check::check(&ProbedLadder, &(net.clone(),), 3);
    vjp_check::check(&ArrayLadder, &(), 4);
    vjp_check::check(&ArrayProbedLadder, &(), 5);
    vjp_check::check(&ArrayProbedLadder, &(net,), 6);
}

/// `name` of the array ladders in the scalar ladders' names: `C[3].v` is
/// `C3.v`.
fn scalar_name(name: &str) -> String {
    name.replace(['[', ']'], "")
}

/// Values of `names` (of a scalar ladder) at the positions of `of` (names of
/// an array ladder): the scalar model's vector in the array model's order.
fn reorder(values: &[f64], names: &[&str], of: &[&str]) -> Vec<f64> {
    of.iter()
        .map(|n| {
            let scalar = scalar_name(n);
            let k = names.iter().position(|s| scalar_name(s) == scalar);
            values[k.unwrap_or_else(|| panic!("no {scalar} for {n}"))]
        })
        .collect()
}

#[test]
fn the_array_ladder_is_rolled_into_loops() {
    let src = ArrayLadder::SOURCE;
    for needle in [
        "for c in 0..79",
        // 320 computed values: on the stack.
        "let mut values = [<T>::from(0.0); 320];",
        "R[2].R * R[2].i = R[2].v (79 times)",
    ] {
        assert!(src.contains(needle), "no `{needle}` in\n{src}");
    }
    assert!(!src.contains("derivatives_part_1"), "{src}");
    // The reverse sweep counts the loops backwards.
    assert!(src.contains("for c in (0..79).rev()"), "{src}");
    // `derivatives` and `observe` in lines: a fraction of the straight code.
    let lines = |src: &str| {
        ["fn derivatives<", "fn observe<"]
            .iter()
            .map(|f| {
                let body = &src[src.find(f).unwrap()..];
                let end = body[1..].find("\n    fn ").map_or(body.len(), |e| e + 1);
                body[..end].lines().count()
            })
            .sum::<usize>()
    };
    let (rolled, straight) = (lines(src), lines(Ladder::SOURCE));
    assert!(
        rolled * 4 < straight,
        "{rolled} lines rolled against {straight} straight"
    );
}

#[test]
fn every_output_of_the_rolled_ladder_is_the_straight_ladders() {
    let (array, scalar) = (ArrayLadder::VARIABLES, Ladder::VARIABLES);
    // The straight ladder has the tagged capacitors' variables besides.
    let tags = scalar.iter().filter(|s| s.ends_with(".tag")).count();
    assert_eq!(array.len() + tags, scalar.len());
    let v: Vec<f64> = (1..=N).map(|k| (0.37 * k as f64).sin()).collect();
    let x_scalar: Vec<f64> = {
        let at = voltage_states();
        let mut x = vec![0.0; N];
        for k in 0..N {
            x[at[k]] = v[k];
        }
        x
    };
    let x = reorder(&x_scalar, Ladder::STATES, ArrayLadder::STATES);
    let mut ders = vec![0.0; N];
    let p = parameters(&ArrayLadder);
    ArrayLadder
        .derivatives(0.0, &x, &p, &(), &mut ders)
        .unwrap();
    let exact = exact_derivatives(&v);
    for (k, name) in ArrayLadder::STATES.iter().enumerate() {
        let section: usize = name[2..name.find(']').unwrap()].parse().unwrap();
        let e = exact[section - 1];
        assert!(
            (ders[k] - e).abs() < 1e-12,
            "der({name}) = {}, not {e}",
            ders[k]
        );
    }
    let mut out_scalar = vec![0.0; scalar.len()];
    let p_scalar = parameters(&Ladder);
    Ladder
        .observe(0.0, &x_scalar, &p_scalar, &(), &mut out_scalar)
        .unwrap();
    let expected = reorder(&out_scalar, scalar, array);
    let mut out = vec![0.0; array.len()];
    ArrayLadder.observe(0.0, &x, &p, &(), &mut out).unwrap();
    for (k, name) in array.iter().enumerate() {
        assert!(
            (out[k] - expected[k]).abs() < 1e-12,
            "{name} = {}, not {}",
            out[k],
            expected[k]
        );
    }
}

#[test]
fn the_rolled_ladder_in_dual_numbers_is_the_circuits_jacobian() {
    use modia_runtime::num_dual::Dual64;
    let p: Vec<Dual64> = parameters(&ArrayLadder)
        .into_iter()
        .map(Dual64::from)
        .collect();
    let exact_zero = exact_derivatives(&vec![0.0; N]);
    for section in [1, 2, 41, N] {
        let name = format!("C[{section}].v");
        let j = ArrayLadder::STATES.iter().position(|s| *s == name).unwrap();
        let x: Vec<Dual64> = (0..N)
            .map(|k| Dual64::new(0.0, if k == j { 1.0 } else { 0.0 }))
            .collect();
        let mut ders = vec![Dual64::from(0.0); N];
        ArrayLadder
            .derivatives(Dual64::from(0.0), &x, &p, &(), &mut ders)
            .unwrap();
        let mut unit = vec![0.0; N];
        unit[section - 1] = 1.0;
        let column: Vec<f64> = (exact_derivatives(&unit).iter().zip(&exact_zero))
            .map(|(a, b)| a - b)
            .collect();
        for (k, d) in ders.iter().enumerate() {
            let s = ArrayLadder::STATES[k];
            let row: usize = s[2..s.find(']').unwrap()].parse().unwrap();
            assert!(
                (d.eps - column[row - 1]).abs() < 1e-12,
                "d der({s}) / d {name} = {}, not {}",
                d.eps,
                column[row - 1]
            );
        }
    }
}

#[test]
fn the_rolled_ladder_simulates_as_the_straight_one() {
    let options = Options::default().rtol(1e-10).atol(1e-12);
    let rolled = Simulation::new(ArrayLadder)
        .simulate(0.0, 2.0, &options)
        .unwrap();
    let straight = Simulation::new(Ladder)
        .simulate(0.0, 2.0, &options)
        .unwrap();
    for k in [1, 2, 10, 40, N] {
        let (a, b) = (
            rolled.at(&format!("C[{k}].v"), 2.0).unwrap(),
            straight.at(&format!("C{k}.v"), 2.0).unwrap(),
        );
        assert!((a - b).abs() < 1e-10, "C[{k}].v(2) = {a}, not {b}");
    }
}

#[test]
fn a_slot_in_a_rolled_model_reads_the_loops_results() {
    let x = check_probe_physics(&ArrayProbedLadder, |k| format!("C[{k}].v"));
    // With a network in the slot, the rolled model is the straight one.
    let states = ArrayProbedLadder::STATES;
    let net = probe_net(&ArrayProbedLadder);
    let slots = (net,);
    let with_weights = |mut p: Vec<f64>| {
        p.extend(modia_runtime::Slots::initial_weights(&slots));
        p
    };
    let x_straight = reorder(&x, states, ProbedLadder::STATES);
    let (mut straight, mut ders) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    ProbedLadder
        .derivatives(
            0.5,
            &x_straight,
            &with_weights(parameters(&ProbedLadder)),
            &slots,
            &mut straight,
        )
        .unwrap();
    ArrayProbedLadder
        .derivatives(
            0.5,
            &x,
            &with_weights(parameters(&ArrayProbedLadder)),
            &slots,
            &mut ders,
        )
        .unwrap();
    let expected = reorder(&straight, ProbedLadder::STATES, states);
    for (k, name) in states.iter().enumerate() {
        assert!(
            (ders[k] - expected[k]).abs() < 1e-12,
            "der({name}) = {}, not {}",
            ders[k],
            expected[k]
        );
    }
}

#[test]
fn the_rolled_parameter_defaults_and_start_values_are_the_elements() {
    // `R[k].R = Rs[k]` and `C[k].C = Cs[k]` lie one after the other: one
    // loop of 160.
    let src = ArrayLadder::SOURCE;
    let at = src.find("fn resolve_parameters").unwrap();
    let end = at + src[at..].find("\n    fn ").unwrap();
    assert!(
        src[at..end].contains("for c in 0..160 {"),
        "{}",
        &src[at..end]
    );
    let p = parameters(&ArrayLadder);
    let named = |name: &str| {
        p[ArrayLadder::PARAMETERS
            .iter()
            .position(|s| *s == name)
            .unwrap()]
    };
    for k in 1..=N {
        assert_eq!(named(&format!("R[{k}].R")), r(k), "R[{k}].R");
        assert_eq!(named(&format!("C[{k}].C")), c(k), "C[{k}].C");
    }
    // A value set from outside is kept, and the bound element follows it.
    let mut given = vec![None; p.len()];
    let rs3 = ArrayLadder::PARAMETERS
        .iter()
        .position(|s| *s == "Rs[3]")
        .unwrap();
    let r3 = ArrayLadder::PARAMETERS
        .iter()
        .position(|s| *s == "R[3].R")
        .unwrap();
    given[rs3] = Some(7.5);
    let mut set = vec![0.0; p.len()];
    ArrayLadder.resolve_parameters(&given, &mut set);
    assert_eq!((set[rs3], set[r3]), (7.5, 7.5));
    // The partials of the defaults: R[3].R moves with Rs[3], nothing else.
    assert_eq!(ArrayLadder.parameter_partials(&given, rs3), vec![(r3, 1.0)]);
    assert_eq!(ArrayLadder.parameter_partials(&given, r3), vec![]);
    // Start values: every capacitor starts at 0 (the default).
    let mut x0 = vec![1.0; N];
    ArrayLadder.initial_state(&p, &mut x0);
    assert_eq!(x0, vec![0.0; N]);
}
