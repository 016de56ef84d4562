use modia_runtime::{Scalar, model};

fn len<T: Scalar>(x: T, y: T) -> T {
    (x * x + y * y).sqrt()
}

model! {
    model Pendulum {
        param L = 1;
        var x(init = 0.5), y(start = -1), vx(init = 0), vy, F;
        equations {
            der(x) = vx;
            der(y) = vy;
            der(vx) = -F * x;
            der(vy) = -F * y - 9.81;
            len(x, y) = L;
        }
    }

    derivative len(x, y) = [x / len(x, y)];
}

fn main() {}
