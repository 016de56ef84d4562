use modia_runtime::model;

model! {
    model Typo {
        var x(init = 1.0);
        equations { der(x) = -tahn(x); }
    }
}

fn main() {}
