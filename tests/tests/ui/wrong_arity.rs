use modia_runtime::model;

model! {
    model Arity {
        var x, y;
        equations { der(x) = atan2(x); y = sin(x, 2); }
    }
}

fn main() {}
