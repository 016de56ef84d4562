use modia_runtime::model;

model! {
    model Twice {
        var x(init = 1, init = 2);
        equations { der(x) = -x; }
    }

    model Start {
        var x(start = 1, init = 0, start = 2);
        equations { der(x) = -x; }
    }

    model Decay {
        param k = 1.0;
        var x(init = 1.0);
        equations { der(x) = -k * x; }
    }

    model Uses {
        a: Decay(k = 2, k = 3);
        b: Decay(x(init = 1), x(init = 2));
        c: Decay(x(init = 1), x.init = 2);
    }

    model Extends {
        extends Decay(k = 1, k = 2);
    }
}

fn main() {}
