use modia_runtime::model;

model! {
    model Loop {
        var x, a, b;
        equations { der(x) = a; a = b + x; b = 2 * a; }
    }
}

fn main() {}
