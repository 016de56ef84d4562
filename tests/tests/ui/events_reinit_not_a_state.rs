use modia_runtime::model;

model! {
    model Ball {
        param g = 9.81;
        var h(init = 1.0), v(init = 0.0), energy;
        equations {
            der(h) = v;
            der(v) = -g;
            energy = g * h + v^2 / 2;
            when h < 0 { reinit(energy, 0); }
        }
    }
}

fn main() {}
