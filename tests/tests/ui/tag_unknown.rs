use modia_runtime::model;

model! {
    model Base {
        param d = 0.1;
        var v(init = 1.0), f;
        equations {
            #[name(drag)] f = d * v;
            der(v) = -f;
        }
    }
    // `tag` names inherited equations; a misspelt one is an error at its name.
    model GreyBox {
        extends Base;
        #[replace_with_ann(drag_net)] tag darg;
    }
    // Only `#[replace_with_ann(..)]` can be attached.
    model Renamed {
        extends Base;
        #[name(friction)] tag drag;
    }
}

fn main() {}
