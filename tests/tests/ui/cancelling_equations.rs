use modia_runtime::model;

model! {
    model ZeroTimesDer {
        var x(init = 1.0);
        equations { 0 * der(x) = -x; }
    }

    model DerMinusDer {
        var x(init = 1.0);
        equations { der(x) - der(x) = x; }
    }

    model ZeroTimesVar {
        var x, y;
        equations {
            0 * y = x;
            x = 1;
        }
    }

    model SameSides {
        var x(init = 1.0), y;
        equations {
            der(x) = -x;
            y = y;
        }
    }

    model Difference {
        var x, y;
        equations {
            y - y = x;
            x = 2;
        }
    }
}

fn main() {}
