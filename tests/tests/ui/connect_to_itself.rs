use modia_runtime::library::electrical::{Ground, Resistor};
use modia_runtime::model;

model! {
    model Loop {
        R: Resistor;
        G: Ground;
        connect(R.p, R.p);
        connect(R.n, G.p);
    }
}

fn main() {}
