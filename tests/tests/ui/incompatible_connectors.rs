use modia_runtime::library::electrical::{Ground, Resistor};
use modia_runtime::library::heat::FixedTemperature;
use modia_runtime::model;

model! {
    model Mixed {
        R: Resistor;
        hot: FixedTemperature;
        ground: Ground;
        connect(R.p, hot.port);
        connect(R.n, ground.p);
        connect(R.v, ground.p);
    }
}

fn main() {}
