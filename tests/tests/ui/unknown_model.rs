//! A base or component type that names no model in scope: the modeler sees
//! rustc's "cannot find macro" at the name (a proc macro cannot see what is
//! in scope, see the README's "Errors" notes), and rustc's hint where a
//! model of that name exists elsewhere.
use modia_runtime::model;

model! {
    model Base {
        var x(init = 1.0);
        equations { der(x) = -x; }
    }

    model A {
        extends NoSuchBase;
    }

    model B {
        r: Resistor;
    }
}

fn main() {}
