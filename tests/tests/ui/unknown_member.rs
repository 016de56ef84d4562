use modia_runtime::library::electrical::{Ground, Resistor};
use modia_runtime::model;

model! {
    model Circuit {
        R: Resistor;
        G: Ground;
        var a, b, c, d;
        connect(R.n, G.p);
        equations {
            R.p.v = 1;
            a = R.zz;
            b = R.p.q;
            c = S.v;
            d = R;
        }
    }
}

fn main() {}
