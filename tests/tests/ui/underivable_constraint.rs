use modia_runtime::{Scalar, model};

fn f<T: Scalar>(x: T) -> T {
    x * x
}

model! {
    model Constrained {
        var x(init = 1), y;
        equations { der(x) = y; f(x) = 1; }
    }
}

fn main() {}
