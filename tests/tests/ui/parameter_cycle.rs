use modia_runtime::model;

model! {
    model Cycle {
        param a = 2 * b, b = a + 1;
        var x;
        equations { der(x) = a; }
    }
}

fn main() {}
