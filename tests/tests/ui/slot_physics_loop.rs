use modia_runtime::model;

model! {
    model SelfLoop {
        var x(init = 1), a, b;
        equations {
            der(x) = -a;
            #[replace_with_ann(s)]
            a = b + x;
            #[replace_with_ann(s)]
            b = 0.5 * a;
        }
    }
}

fn main() {}
