use modia_runtime::model;

model! {
    model Nested {
        discrete var n;
        var x(init = 0.0);
        equations {
            der(x) = 1;
            when x > 1 {
                when x > 2 { n = 1; }
            }
        }
    }
}

fn main() {}
