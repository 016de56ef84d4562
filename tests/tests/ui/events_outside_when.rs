use modia_runtime::model;

model! {
    model Outside {
        var x(init = 0.0), y, z;
        equations {
            der(x) = 1;
            y = sample(0, 1);
            z = terminal();
        }
    }

    model InCondition {
        var x(init = 0.0);
        equations {
            der(x) = if initial() { 1 } else { 0 };
        }
    }
}

fn main() {}
