//! Activation functions of dense layers, generic over the scalar.

use crate::Scalar;

/// The nonlinearity applied after a dense layer's affine map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Activation {
    /// `max(x, 0)` (derivative 0 at and below zero, as in Flux).
    Relu,
    /// `tanh(x)`.
    Tanh,
    /// `1 / (1 + e^-x)`.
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
            Activation::Tanh => x.tanh(),
            Activation::Sigmoid => (T::from(1.0) + (-x).exp()).recip(),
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
    use num_dual::Dual64;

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
}
