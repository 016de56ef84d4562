//! Activation functions of dense layers, generic over the scalar.

use crate::{Scalar, math};

/// The nonlinearity applied after a dense layer's affine map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Activation {
    /// `max(x, 0)` (derivative 0 at and below zero, as in Flux).
    Relu,
    /// `tanh(x)`, as the builtin [`math::tanh`] (finite at any `x`).
    Tanh,
    /// `1 / (1 + e^-x)`, computed without overflow.
    Sigmoid,
    /// `ln(1 + e^x)`, computed without overflow.
    Softplus,
    /// `x`: for output layers.
    Identity,
}

impl Activation {
    /// Applies the activation.
    #[inline]
    pub fn apply<T: Scalar>(self, x: T) -> T {
        match self {
            Activation::Relu => {
                if x.value() > 0.0 {
                    x
                } else {
                    T::from(0.0)
                }
            }
            Activation::Tanh => math::tanh(x),
            Activation::Sigmoid => {
                // With e = e^-|x| ≤ 1 nothing overflows: σ = 1 / (1 + e)
                // for x ≥ 0, e / (1 + e) below, σ' = e / (1 + e)².
                let v = x.value();
                let e = (-v.abs()).exp();
                let s = if v >= 0.0 {
                    1.0 / (1.0 + e)
                } else {
                    e / (1.0 + e)
                };
                math::with_slope(x, s, || e / ((1.0 + e) * (1.0 + e)))
            }
            Activation::Softplus => {
                // ln(1 + e^x) = max(x, 0) + ln(1 + e^-|x|)
                let positive = if x.value() > 0.0 { x } else { T::from(0.0) };
                let abs = if x.value() < 0.0 { -x } else { x };
                positive + (-abs).exp().ln_1p()
            }
            Activation::Identity => x,
        }
    }

    /// The derivative `σ'(z)` at the pre-activation `z`, given `a = σ(z)`
    /// (what backpropagation needs; 0 for relu at and below zero, as
    /// [`Activation::apply`] differentiates it).
    #[inline]
    pub fn slope(self, z: f64, a: f64) -> f64 {
        match self {
            Activation::Relu => {
                if z > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
            Activation::Tanh => 1.0 - a * a,
            Activation::Sigmoid => a * (1.0 - a),
            Activation::Softplus => Activation::Sigmoid.apply(z),
            Activation::Identity => 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Activation::{Identity, Relu, Sigmoid, Softplus, Tanh};
    use num_dual::{Dual64, DualNum, DualSVec64};

    #[test]
    fn values_and_derivatives_match_the_formulas() {
        for x in [-3.0, -0.2, 0.4, 25.0] {
            let d = Dual64::new(x, 1.0);
            let relu = Activation::Relu.apply(d);
            assert_eq!(
                (relu.re, relu.eps),
                if x > 0.0 { (x, 1.0) } else { (0.0, 0.0) }
            );
            let s = Activation::Sigmoid.apply(d);
            let sig = 1.0 / (1.0 + (-x).exp());
            assert!((s.re - sig).abs() < 1e-15 && (s.eps - sig * (1.0 - sig)).abs() < 1e-15);
            let sp = Activation::Softplus.apply(d);
            assert!((sp.re - (1.0 + x.exp()).ln()).abs() < 1e-12, "{x}");
            assert!((sp.eps - sig).abs() < 1e-14);
            let t = Activation::Tanh.apply(d);
            assert!((t.eps - (1.0 - x.tanh().powi(2))).abs() < 1e-15);
            assert_eq!(Activation::Identity.apply(d), d);
            for act in [Relu, Tanh, Sigmoid, Softplus, Identity] {
                let y = act.apply(d);
                assert!((act.slope(x, y.re) - y.eps).abs() < 1e-15, "{act:?} at {x}");
            }
        }
        // No overflow for large arguments.
        assert!((Activation::Softplus.apply(800.0) - 800.0).abs() < 1e-12);
    }

    /// `act` at `x` in `f64`, `Dual64` and `DualSVec64<2>` (seeds 1 and -3)
    /// has the value `value` and the slope `slope`, to `tol` relative, and
    /// [`Activation::slope`] agrees.
    fn check(act: Activation, x: f64, value: f64, slope: f64, tol: f64) {
        let close = |what: &str, got: f64, want: f64| {
            assert!(
                (got - want).abs() <= tol * want.abs(),
                "{act:?} {what} at {x:e}: {got:e}, expected {want:e}"
            );
        };
        close("value", act.apply(x), value);
        let d = act.apply(Dual64::new(x, 1.0));
        close("value in Dual64", d.re, value);
        close("slope in Dual64", d.eps, slope);
        let v = act.apply(DualSVec64::<2>::with_partials(x, &[1.0, -3.0]));
        close("value in DualSVec64", v.value(), value);
        close("slope in DualSVec64", v.partial(0), slope);
        close("slope in DualSVec64", v.partial(1), -3.0 * slope);
        let back = act.slope(x, value);
        assert!(
            (back - slope).abs() <= 1e-15,
            "{act:?} backprop slope at {x:e}: {back:e}"
        );
    }

    #[test]
    fn large_arguments_give_the_limits_with_finite_slopes() {
        // Sigmoid was (1 + e^-x)^-1: at x = -1e4 that is 1 / inf with the
        // slope inf · 0 = NaN; tanh was sinh / cosh, NaN beyond 355.
        for x in [400.0, 1e4] {
            let tail = (-x).exp(); // e^-400 ≈ 1.9e-174, e^-1e4 = 0
            check(Tanh, x, 1.0, 0.0, 0.0);
            check(Tanh, -x, -1.0, 0.0, 0.0);
            check(Sigmoid, x, 1.0, tail, 1e-15);
            check(Sigmoid, -x, tail, tail, 1e-15);
            check(Softplus, x, x, 1.0, 1e-15);
            check(Softplus, -x, tail, tail, 1e-15);
            check(Relu, x, x, 1.0, 0.0);
            check(Relu, -x, 0.0, 0.0, 0.0);
            check(Identity, -x, -x, 1.0, 0.0);
        }
    }

    #[test]
    fn moderate_arguments_are_unchanged() {
        // Against the previous formulas, to 1e-15 relative.
        for x in [-6.0, -2.5, -0.7, -0.01, 0.0, 0.2, 1.3, 4.0, 9.0] {
            let v = DualSVec64::<2>::with_partials(x, &[1.0, -3.0]);
            let old = [
                v.sinh() / v.cosh(),
                (DualSVec64::<2>::from(1.0) + (-v).exp()).recip(),
            ];
            for (act, old) in [Tanh, Sigmoid].into_iter().zip(old) {
                if act == Tanh && x.abs() > 1.0 {
                    // sinh / cosh loses digits there; math::tests pins the
                    // slope against 30-digit values.
                    continue;
                }
                let new = act.apply(v);
                for (what, a, b) in [
                    ("value", new.value(), old.value()),
                    ("∂0", new.partial(0), old.partial(0)),
                    ("∂1", new.partial(1), old.partial(1)),
                ] {
                    assert!(
                        (a - b).abs() <= 1e-15 * b.abs(),
                        "{act:?} {what} at {x}: {a:e} vs {b:e}"
                    );
                }
            }
        }
    }
}
