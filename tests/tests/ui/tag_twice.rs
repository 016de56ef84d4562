use modia_runtime::model;

model! {
    model Base {
        var x(init = 1.0), y;
        equations {
            #[name(decay)] der(x) = -y;
            #[name(d)] y = x;
        }
    }

    model Grey {
        extends Base;
        #[replace_with_ann(s)]
        tag d, d;
    }
}

fn main() {}
