use modia_runtime::library::translational::Mass;
use modia_runtime::model;

model! {
    model Base {
        param d = 0.1;
        var v(init = 1.0);
        equations { #[name(drag)] der(v) = -d * v; }
    }
    // A misspelt name of a base of this block.
    model Undragged {
        extends Base;
        remove darg;
        equations { der(v) = 0; }
    }
    // A base of another crate, whose equations have other names.
    model Floating {
        extends Mass;
        remove gravity;
        equations { a = 0; }
    }
}

fn main() {}
