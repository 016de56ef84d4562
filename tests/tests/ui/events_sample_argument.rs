use modia_runtime::model;

model! {
    model Clocked {
        param Ts = 0.1;
        discrete var n, m;
        var x(init = 0.0);
        equations {
            der(x) = 1;
            when sample(x, Ts) { n = pre(n) + 1; }
            when sample(0, time + Ts) { m = 0; }
        }
    }
}

fn main() {}
