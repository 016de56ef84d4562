use modia_runtime::model;

model! {
    model Base {
        var x(init = 1.0), y;
        equations {
            #[name(decay)] der(x) = -x;
            #[name(out)] y = x;
        }
    }

    model TwoReplaces {
        extends Base;
        equations { #[replaces(out)] #[replaces(decay)] y = 2 * x; }
    }

    model BadNames {
        var a, b, c, d(init = 0.0);
        equations {
            #[name(a, b)] a = 1;
            #[name = "b"] b = 2;
            #[name()] c = 3;
            #[name(d)] #[name(e)] der(d) = a + b + c;
        }
    }
}

fn main() {}
