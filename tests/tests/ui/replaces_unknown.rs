use modia_runtime::model;

model! {
    model Base {
        param d = 0.1;
        var v(init = 1.0);
        equations { #[name(drag)] der(v) = -d * v; }
    }
    model Variant {
        extends Base;
        remove lift;
        equations { #[replaces(darg)] der(v) = -d * v * v; }
    }
}

fn main() {}
