use modia_runtime::model;

model! {
    model Tagged {
        var x(init = 1.0), a, c;
        equations {
            der(x) = c;
            #[replace_with_ann(s, inputs = [c])]
            a = 2 * x;
            c = a + 1;
        }
    }
}

fn main() {}
