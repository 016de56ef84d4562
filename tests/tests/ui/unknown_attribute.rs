use modia_runtime::model;

model! {
    model Attr {
        var x;
        equations { #[nmae(decay)] der(x) = -x; }
    }
}

fn main() {}
