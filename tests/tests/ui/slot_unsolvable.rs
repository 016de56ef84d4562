use modia_runtime::model;

model! {
    model TaggedConstraint {
        param L = 1, m = 1, g = 9.81;
        var x(init = 0.5), y(start = -1), vx(init = 0), vy, F;
        equations {
            der(x) = vx;
            der(y) = vy;
            m * der(vx) = -F * x / L;
            m * der(vy) = -F * y / L - m * g;
            #[replace_with_ann(rod)]
            x * x + y * y = L * L;
        }
    }
}

fn main() {}
