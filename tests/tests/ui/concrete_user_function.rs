use modia_runtime::model;

fn halve(x: f64) -> f64 {
    x / 2.0
}

model! {
    model Decay {
        var x(init = 1.0);
        equations { der(x) = -halve(x); }
    }
}

fn main() {}
