use modia_runtime::model;

model! {
    model DerParam {
        param T = 1.0;
        var x;
        equations { der(T) = x; der(x) = 1; }
    }
}

fn main() {}
