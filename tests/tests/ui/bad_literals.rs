use modia_runtime::model;

model! {
    model Literals {
        var a, b, c, d, e, f, x(init = 1.0);
        equations {
            der(x) = -x;
            a = x / 0;
            b = x / 0.0;
            c = x / (1 - 1);
            d = 1e999 * x;
            e = 1u8 * x;
            f = 2i32 + 1.0f32 * x;
        }
    }
}

fn main() {}
