use modia_runtime::model;

model! {
    model Decay {
        param k = 2.0;
        var x(init = 1.0);
        equations { der(x) = -kk * x; }
    }
}

fn main() {}
