use modia_runtime::model;

model! {
    model Constant {
        param p = 2.0;
        var x(init = 1.0);
        equations {
            der(x) = -x;
            0 = 1;
            p = 2;
        }
    }

    model AssignsTime {
        var x(init = 1.0);
        equations {
            der(x) = -x;
            time = 1;
        }
    }
}

fn main() {}
