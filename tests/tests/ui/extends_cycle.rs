use modia_runtime::model;

model! {
    model A { extends B; var x(init = 0.0); equations { der(x) = 1; } }
    model B { extends A; }
}

fn main() {}
