//! Bounds on parameters (a positive mass, a ratio in (0, 1)) by
//! reparameterisation, whatever the optimiser: it works on unconstrained
//! `u`, the model sees `x(u)`, always strictly inside the bounds, and the
//! gradient is pulled back by the chain rule.
//!
//! ```
//! use modia_runtime::train::{Adam, Bound, Bounds};
//!
//! // A mass m > 0 fitted to (m − 2)², from m = 0.5.
//! let bounds = Bounds::new(vec![Bound::Lower(0.0)])?;
//! let mut u = bounds.to_unconstrained(&[0.5])?;
//! let mut adam = Adam::new(0.05);
//! for _ in 0..500 {
//!     let m = bounds.to_constrained(&u);
//!     let g = bounds.pull_back(&u, &[2.0 * (m[0] - 2.0)]);
//!     adam.update(&mut u, &g)?;
//! }
//! assert!((bounds.to_constrained(&u)[0] - 2.0).abs() < 1e-3);
//! # Ok::<(), modia_runtime::train::OptimizerError>(())
//! ```

use super::OptimizerError;
use crate::error::num;
use std::fmt;

/// The range of one parameter `x`, and how it is reached from an
/// unconstrained `u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// Any finite value: `x = u`.
    Free,
    /// `x > lo`: `x = lo + exp(u)`.
    Lower(f64),
    /// `x < hi`: `x = hi − exp(u)`.
    Upper(f64),
    /// `lo < x < hi`: `x = lo + (hi − lo)·sigmoid(u)`.
    Between(f64, f64),
}

impl fmt::Display for Bound {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Bound::Free => f.write_str("free"),
            Bound::Lower(lo) => write!(f, "x > {}", num(lo)),
            Bound::Upper(hi) => write!(f, "x < {}", num(hi)),
            Bound::Between(lo, hi) => write!(f, "{} < x < {}", num(lo), num(hi)),
        }
    }
}

/// `1 / (1 + exp(−u))` without overflow for either sign of `u`.
fn sigmoid(u: f64) -> f64 {
    if u >= 0.0 {
        1.0 / (1.0 + (-u).exp())
    } else {
        let e = u.exp();
        e / (1.0 + e)
    }
}

impl Bound {
    /// Finite limits, the lower below the upper.
    fn is_valid(&self) -> bool {
        match *self {
            Bound::Free => true,
            Bound::Lower(a) | Bound::Upper(a) => a.is_finite(),
            Bound::Between(lo, hi) => lo.is_finite() && hi.is_finite() && lo < hi,
        }
    }

    /// `u` of `x`, if `x` is finite and strictly inside.
    fn unconstrained(&self, x: f64) -> Option<f64> {
        let inside = x.is_finite()
            && match *self {
                Bound::Free => true,
                Bound::Lower(lo) => x > lo,
                Bound::Upper(hi) => x < hi,
                Bound::Between(lo, hi) => lo < x && x < hi,
            };
        inside.then(|| match *self {
            Bound::Free => x,
            Bound::Lower(lo) => (x - lo).ln(),
            Bound::Upper(hi) => (hi - x).ln(),
            // ln(t / (1 − t)) for t = (x − lo)/(hi − lo), without 1 − t.
            Bound::Between(lo, hi) => (x - lo).ln() - (hi - x).ln(),
        })
    }

    /// `x` of `u`.
    fn constrained(&self, u: f64) -> f64 {
        match *self {
            Bound::Free => u,
            Bound::Lower(lo) => lo + u.exp(),
            Bound::Upper(hi) => hi - u.exp(),
            Bound::Between(lo, hi) => lo + (hi - lo) * sigmoid(u),
        }
    }

    /// `dx/du` at `u`.
    fn derivative(&self, u: f64) -> f64 {
        match *self {
            Bound::Free => 1.0,
            Bound::Lower(_) => u.exp(),
            Bound::Upper(_) => -u.exp(),
            // sigmoid' = sigmoid(u)·(1 − sigmoid(u)) = sigmoid(u)·sigmoid(−u).
            Bound::Between(lo, hi) => (hi - lo) * sigmoid(u) * sigmoid(-u),
        }
    }
}

/// One [`Bound`] per parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds(Vec<Bound>);

impl Bounds {
    /// The bounds, checked: limits finite, the lower below the upper.
    pub fn new(bounds: Vec<Bound>) -> Result<Bounds, OptimizerError> {
        match bounds.iter().position(|b| !b.is_valid()) {
            None => Ok(Bounds(bounds)),
            Some(index) => Err(OptimizerError::InvalidBound {
                index,
                bound: bounds[index],
            }),
        }
    }

    /// `n` free parameters.
    pub fn free(n: usize) -> Bounds {
        Bounds(vec![Bound::Free; n])
    }

    /// The bound of each parameter.
    pub fn bounds(&self) -> &[Bound] {
        &self.0
    }

    /// The unconstrained `u` of the parameters `x`, which must be finite,
    /// strictly inside their bounds, one per bound; an error names the
    /// first that is not, its value and its bound.
    pub fn to_unconstrained(&self, x: &[f64]) -> Result<Vec<f64>, OptimizerError> {
        self.check_length(x.len())?;
        self.0
            .iter()
            .zip(x)
            .enumerate()
            .map(|(index, (bound, &value))| {
                bound
                    .unconstrained(value)
                    .ok_or(OptimizerError::OutOfBounds {
                        index,
                        value,
                        bound: *bound,
                    })
            })
            .collect()
    }

    /// The parameters `x` of `u`: strictly inside the bounds while
    /// `exp(u)` neither overflows nor rounds `x` onto a limit (|u| up to
    /// about 36 for `Between`, far more for one-sided bounds).
    ///
    /// # Panics
    ///
    /// If `u` and the bounds differ in length (`u` comes from
    /// [`Bounds::to_unconstrained`], so that is a bug of the caller).
    pub fn to_constrained(&self, u: &[f64]) -> Vec<f64> {
        self.assert_length(u.len());
        self.0
            .iter()
            .zip(u)
            .map(|(b, &u)| b.constrained(u))
            .collect()
    }

    /// The gradient with respect to `u`, `dL/du = dL/dx · dx/du`, from the
    /// gradient `gradient_x` with respect to `x` at `x(u)`.
    ///
    /// # Panics
    ///
    /// If `u`, `gradient_x` and the bounds differ in length.
    pub fn pull_back(&self, u: &[f64], gradient_x: &[f64]) -> Vec<f64> {
        self.assert_length(u.len());
        self.assert_length(gradient_x.len());
        self.0
            .iter()
            .zip(u)
            .zip(gradient_x)
            .map(|((b, &u), &g)| g * b.derivative(u))
            .collect()
    }

    fn check_length(&self, parameters: usize) -> Result<(), OptimizerError> {
        if parameters == self.0.len() {
            Ok(())
        } else {
            Err(OptimizerError::BoundsLength {
                bounds: self.0.len(),
                parameters,
            })
        }
    }

    fn assert_length(&self, n: usize) {
        if let Err(e) = self.check_length(n) {
            panic!("{e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::Adam;

    fn all_kinds() -> Bounds {
        Bounds::new(vec![
            Bound::Free,
            Bound::Lower(0.0),
            Bound::Lower(-2.0),
            Bound::Upper(1.0),
            Bound::Between(0.0, 10.0),
            Bound::Between(-3.0, -1.0),
        ])
        .unwrap()
    }

    #[test]
    fn values_inside_make_the_round_trip() {
        let bounds = all_kinds();
        let points = [
            [-7.5, 1e-8, -1.5, -3.0, 0.001, -2.9],
            [0.0, 3.5, 4.0, 0.9, 5.0, -2.0],
            [1e6, 1e6, 1e3, -1e5, 9.999, -1.01],
        ];
        for x in points {
            let u = bounds.to_unconstrained(&x).unwrap();
            let back = bounds.to_constrained(&u);
            for (a, b) in x.iter().zip(&back) {
                assert!((a - b).abs() <= 1e-14 * a.abs(), "{x:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn the_pull_back_is_the_chain_rule() {
        // L(x) = Σ (k + 1) xₖ³, dL/dx = 3 (k + 1) xₖ².
        let bounds = all_kinds();
        let loss = |x: &[f64]| -> f64 {
            x.iter()
                .enumerate()
                .map(|(k, x)| (k + 1) as f64 * x.powi(3))
                .sum()
        };
        let u = [0.3, -1.2, 0.7, 0.4, -2.0, 1.5];
        let x = bounds.to_constrained(&u);
        let dx: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(k, x)| 3.0 * (k + 1) as f64 * x * x)
            .collect();
        let du = bounds.pull_back(&u, &dx);
        let h = 1e-6;
        for k in 0..u.len() {
            let mut up = u;
            let mut down = u;
            up[k] += h;
            down[k] -= h;
            let fd = (loss(&bounds.to_constrained(&up)) - loss(&bounds.to_constrained(&down)))
                / (2.0 * h);
            assert!(
                (du[k] - fd).abs() <= 1e-7 * fd.abs().max(1.0),
                "{k}: {} vs {fd}",
                du[k]
            );
        }
    }

    #[test]
    fn adam_through_a_lower_bound_approaches_it_from_inside() {
        // (x + 1)² is smallest at x = −1, outside x > 0: x → 0⁺.
        let bounds = Bounds::new(vec![Bound::Lower(0.0)]).unwrap();
        let mut u = bounds.to_unconstrained(&[2.0]).unwrap();
        let mut adam = Adam::new(0.1);
        let mut last = 2.0;
        // dL/du = 2 (x + 1) x vanishes with x: Adam slows down (as 1/k).
        for _ in 0..3000 {
            let x = bounds.to_constrained(&u)[0];
            assert!(x > 0.0 && x <= last, "{x} after {last}");
            last = x;
            let g = bounds.pull_back(&u, &[2.0 * (x + 1.0)]);
            adam.update(&mut u, &g).unwrap();
        }
        assert!(last < 1e-3, "{last}");
    }

    #[test]
    fn the_sigmoid_bound_stays_inside_for_large_arguments() {
        let bounds = Bounds::new(vec![Bound::Between(1.0, 2.0); 2]).unwrap();
        let x = bounds.to_constrained(&[-30.0, 30.0]);
        assert!(x[0] > 1.0 && x[0] < 1.0 + 1e-12, "{}", x[0]);
        assert!(x[1] < 2.0 && x[1] > 2.0 - 1e-12, "{}", x[1]);
        let g = bounds.pull_back(&[-800.0, 800.0], &[1.0, 1.0]);
        assert_eq!(g, [0.0, 0.0]);
    }

    #[test]
    fn invalid_bounds_and_values_outside_are_named() {
        let err = Bounds::new(vec![Bound::Free, Bound::Between(2.0, 1.0)]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "the bound of parameter 1 (2 < x < 1) is invalid: limits must be finite, and the lower below the upper"
        );
        let err = Bounds::new(vec![Bound::Lower(f64::NAN)]).unwrap_err();
        assert!(err.to_string().contains("(x > NaN) is invalid"), "{err}");
        let bounds = all_kinds();
        let err = bounds
            .to_unconstrained(&[0.0, 0.0, 0.0, 0.0, 1.0, -2.0])
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "parameter 1 is 0, not strictly inside its bound (x > 0)"
        );
        let err = bounds
            .to_unconstrained(&[f64::INFINITY, 1.0, 0.0, 0.0, 1.0, -2.0])
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "parameter 0 is inf, not strictly inside its bound (free)"
        );
        let err = bounds
            .to_unconstrained(&[0.0, 1.0, 0.0, 0.0, 10.0, -2.0])
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "parameter 4 is 10, not strictly inside its bound (0 < x < 10)"
        );
        let err = Bounds::free(2).to_unconstrained(&[1.0]).unwrap_err();
        assert_eq!(err.to_string(), "1 parameters for 2 bounds");
    }
}
