use modia_runtime::model;

model! {
    model Tagged {
        param c = 0.3;
        var x(init = 1.0), f;
        equations {
            der(x) = -f;
            #[replace_with_ann(drag, inputs = [x, speed])]
            f = c * x;
        }
    }
}

fn main() {}
