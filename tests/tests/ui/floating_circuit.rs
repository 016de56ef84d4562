//! A circuit without a ground: its potentials are fixed only up to a
//! constant. It used to compile and fail at run time ("the derivative of
//! state `C.v` is not finite").
use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Resistor};
use modia_runtime::model;

model! {
    model Floating {
        V: ConstantVoltage(V = 1.0);
        R: Resistor;
        C: Capacitor;
        connect(V.p, R.p);
        connect(R.n, C.p);
        connect(C.n, V.n);
    }
}

fn main() {}
