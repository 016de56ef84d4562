use modia_runtime::model;

model! {
    model Counter {
        discrete var n(init = 0), m;
        var x(init = 0.0), y;
        equations {
            der(x) = 1;
            n = x;
            der(m) = 1;
            y = 2 * x;
            when x > 1 {
                reinit(n, 0);
                y = 3;
            }
        }
    }
}

fn main() {}
