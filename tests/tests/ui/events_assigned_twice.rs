use modia_runtime::model;

model! {
    model Twice {
        discrete var n;
        var x(init = 0.0);
        equations {
            der(x) = 1;
            when x > 1 { n = 1; }
            when x > 2 { n = 2; reinit(x, 0); reinit(x, 1); }
        }
    }
}

fn main() {}
