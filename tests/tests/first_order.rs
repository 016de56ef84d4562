//! Modia's first-order test models against their analytic solutions.

use modia_runtime::{Model, Slots, model};

model! {
    /// `T*der(x) + x = 2`: relaxes to 2 with time constant T.
    pub model FirstOrder {
        param T = 0.2;
        var x(init = 0.5);
        equations { T * der(x) + x = 2; }
    }

    /// A first-order filter driven by a sine, with an output equation.
    pub model FirstOrderSine {
        param T = 0.2;
        var u, x(init = 0.3), y;
        equations {
            y = 2 * x;
            T * der(x) + x = u;
            u = sin(time);
        }
    }
}

#[test]
fn generated_model_has_names_and_derivatives() {
    let m = FirstOrderSine;
    assert_eq!(FirstOrderSine::STATES, &["x"]);
    assert_eq!(FirstOrderSine::PARAMETERS, &["T"]);
    assert_eq!(FirstOrderSine::VARIABLES, &["x", "u", "y", "der(x)"]);
    let mut p = [0.0];
    m.resolve_parameters(&[None], &mut p);
    assert_eq!(p, [0.2]);
    let mut dx = [0.0];
    m.derivatives(1.0, &[0.3], &p, &(), &mut dx).unwrap();
    assert!((dx[0] - (1f64.sin() - 0.3) / 0.2).abs() < 1e-15);
    let mut out = [0.0; 4];
    m.observe(1.0, &[0.3], &p, &(), &mut out).unwrap();
    assert_eq!(out[2], 0.6);
    println!("{}", FirstOrderSine::SOURCE);
    let _ = FirstOrder;
    fn takes<S: Slots>(_: &S) {}
    takes(&());
}
