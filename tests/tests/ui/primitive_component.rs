use modia_runtime::model;

model! {
    model Decay {
        var x(init = 1.0);
        equations { der(x) = -x; }
    }

    model Uses {
        a: f64;
        b: Decay;
    }

    model Derived {
        extends bool;
    }
}

fn main() {}
