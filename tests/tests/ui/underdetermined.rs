use modia_runtime::model;

model! {
    model Under {
        var x(init = 1.0), y, z;
        equations { der(x) = y; }
    }
}

fn main() {}
