use modia_runtime::model;

model! {
    model Nonlinear {
        var x, a;
        equations { der(x) = a; sin(a) = x; }
    }
}

fn main() {}
