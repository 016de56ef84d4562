use modia_runtime::model;

model! {
    model TwoCycle {
        var x, y;
        equations {
            x = y;
            y = x;
        }
    }

    model ThreeCycle {
        var x, y, z;
        equations {
            x = y;
            y = z;
            z = x;
        }
    }
}

fn main() {}
