use modia_runtime::model;

model! {
    model Delay {
        var x(init = 1.0), y;
        equations {
            der(x) = -pre(y);
            y = 2 * x;
        }
    }
}

fn main() {}
