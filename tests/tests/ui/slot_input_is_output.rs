use modia_runtime::model;

model! {
    model Tagged {
        param c = 0.3;
        var x(init = 1.0), f, g;
        equations {
            der(x) = -f - g;
            #[replace_with_ann(drag, inputs = [x, g])]
            f = c * x;
            #[replace_with_ann(drag)]
            g = 2 * f;
        }
    }
}

fn main() {}
