//! The generated reverse-mode code (`Model::derivatives_vjp`) of every
//! built-in function and of slots outside loops against vector–Jacobian
//! products computed independently in forward mode (the loops are checked
//! in `loops.rs` and `slot_loops.rs`, every other test model in its file).

#[path = "common/vjp_check.rs"]
mod vjp_check;

use modia_runtime::ann::{Activation, Mlp, Residual};
use modia_runtime::{Scalar, model};

/// `a · tanh(b) + b²`, a user function for the macro to treat as opaque.
pub fn blend<T: Scalar>(a: T, b: T) -> T {
    a * b.tanh() + b * b
}

model! {
    /// Every built-in function of the language, and `if` on states and on time.
    pub model Builtins {
        param k = 0.7, q = 1.3, n = 2.5;
        var x(init = 0.4), y(init = 0.9), z(init = 1.2), u, w, s;
        equations {
            u = sin(x) * cos(y) + tan(0.3 * x) + asin(0.5 * x) + acos(0.4 * y) + atan(z);
            w = atan2(y, x) + sinh(0.2 * z) + cosh(0.3 * x) + tanh(k * y) + exp(-z) + ln(z + 1);
            s = sqrt(z + 2) + abs(x - y) + sign(x) + min(x, y) + max(y, z * q) + pow(z, n) + pow(z, 1.5) + powi(y, 3);
            der(x) = u - k * x + if time < 0.5 { q * y } else { -x / (1 + z * z) };
            der(y) = w / (2 + y * y) + if x > y { blend(x, z) } else { sqrt(y) };
            der(z) = -s * 0.1 + blend(k, y) * z;
        }
    }

    /// A slot outside loops whose physics reads another of its outputs.
    pub model Loads {
        param m = 2, g = 9.81, h = 0.4;
        var x(init = 0.3), v(init = 1), a, f1, f2;
        equations {
            #[replace_with_ann(loads, inputs = [x, v, h])]
            a = h * sin(x) + 1;
            #[replace_with_ann(loads)]
            f1 = m * g * a / (a + v * v);
            #[replace_with_ann(loads)]
            f2 = m * g - f1 * f1 / 10;
            der(x) = v;
            der(v) = (f1 - f2) / m - 0.1 * v;
        }
    }
}

#[test]
fn builtins_ifs_and_user_functions_match_dual_numbers() {
    vjp_check::check(&Builtins, &(), true, 1);
}

#[test]
fn slots_by_network_physics_and_residual_match_dual_numbers() {
    let mlp = Mlp::new(&[3, 5, 2], &[Activation::Tanh, Activation::Identity]).unwrap();
    vjp_check::check(&Loads, &(), true, 4);
    vjp_check::check(&Loads, &(mlp.clone(),), true, 6);
    vjp_check::check(&Loads, &(Residual(mlp),), true, 7);
}
