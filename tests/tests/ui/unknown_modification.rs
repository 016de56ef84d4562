use modia_runtime::library::electrical::{Capacitor, Ground, Resistor};
use modia_runtime::model;

model! {
    model Circuit {
        R: Resistor(Rr = 5.0);
        C: Capacitor(C = 2.0, v(inti = 1.0), i = 3.0);
        ground: Ground;
        connect(R.p, C.p);
        connect(R.n, C.n, ground.p);
    }
}

fn main() {}
