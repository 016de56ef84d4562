use modia_runtime::model;

model! {
    model Singular {
        var a, b, x(init = 0.0);
        equations {
            der(x) = b;
            a = 1;
            2 * a = 3;
        }
    }
}

fn main() {}
