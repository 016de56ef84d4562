use modia_runtime::model;

// Issue 10, defect 2: index reduction differentiated `a = 1` and
// `2 * a = 3` for ever, doubling rows, until rustc ran out of memory; with
// ten more equations it is still an error at once.
model! {
    model Singular {
        var a, b, x(init = 0.0), y0, y1, y2, y3, y4, y5, y6, y7, y8, y9, y10;
        equations {
            der(x) = b;
            a = 1;
            2 * a = 3;
            y0 = x;
            y1 = y0 + 1;
            y2 = y1 + 2;
            y3 = y2 + 3;
            y4 = y3 + 4;
            y5 = y4 + 5;
            y6 = y5 + 6;
            y7 = y6 + 7;
            y8 = y7 + 8;
            y9 = y8 + 9;
            y10 = y9 + 10;
        }
    }
}

fn main() {}
