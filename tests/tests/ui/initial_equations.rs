use modia_runtime::model;

model! {
    /// `der(v) = -k * x` depends on `x` only, which has `init`; `der(x) = v`
    /// on `v`, which `v = 0.5` determines already.
    model OverInitialised {
        param k = 1.0;
        var x(init = 1.0), v;
        equations {
            der(x) = v;
            der(v) = -k * x;
        }
        initial equations {
            v = 0.5;
            der(v) = 0;
            der(x) = 0;
        }
    }
}

fn main() {}
