use modia_runtime::model;

model! {
    model DerExpr {
        var x, y;
        equations { der(x + der(y)) = 1; y = x; }
    }
}

fn main() {}
