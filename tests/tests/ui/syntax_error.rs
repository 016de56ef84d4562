use modia_runtime::model;

model! {
    model Broken {
        var x(init = 1.0);
        equations { der(x) = -x }
    }
}

fn main() {}
