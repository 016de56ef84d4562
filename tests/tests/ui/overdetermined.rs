use modia_runtime::model;

model! {
    model Over {
        var x(init = 1.0), y;
        equations {
            der(x) = -x;
            y = x;
            y = 2 * x;
        }
    }
}

fn main() {}
