use modia_runtime::model;

model! {
    model Twice {
        param a = 1.0;
        var x, a;
        equations { der(x) = a; }
    }
}

fn main() {}
