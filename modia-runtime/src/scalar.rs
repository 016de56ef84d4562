//! The number type that models, solvers and losses are generic over.
//!
//! A [`Scalar`] is `f64` or a forward-mode dual number of `num-dual`. The same
//! generated derivative function and the same solver run on all of them, so a
//! whole simulation can be differentiated by running it in dual numbers.

use num_dual::{Dual64, DualNum, DualSVec64};

/// A real number with optional forward-mode derivative parts.
///
/// Besides the arithmetic of [`DualNum`], the solvers need to read the
/// derivative parts ("partials") of a number, to include them in the step-size
/// control: a step that is accurate for the values can be far off for their
/// sensitivities (see the step-size section of DESIGN.md).
pub trait Scalar: DualNum<Primitive = f64> + Copy + Send + Sync {
    /// Number of derivative directions carried by this type (0 for `f64`).
    const PARTIALS: usize;

    /// The real part of the number.
    #[inline]
    fn value(&self) -> f64 {
        self.re()
    }

    /// The `i`-th derivative part (`0.0` for a zero derivative), `i < PARTIALS`.
    fn partial(&self, i: usize) -> f64;

    /// A number with the given value and the given derivative parts.
    ///
    /// `partials.len()` must not exceed `PARTIALS`; missing parts are zero.
    fn with_partials(value: f64, partials: &[f64]) -> Self;

    /// A constant: the value with zero derivative parts.
    #[inline]
    fn constant(value: f64) -> Self {
        Self::from(value)
    }
}

impl Scalar for f64 {
    const PARTIALS: usize = 0;

    #[inline]
    fn partial(&self, _i: usize) -> f64 {
        0.0
    }

    #[inline]
    fn with_partials(value: f64, partials: &[f64]) -> Self {
        debug_assert!(partials.is_empty());
        value
    }
}

impl Scalar for Dual64 {
    const PARTIALS: usize = 1;

    #[inline]
    fn partial(&self, _i: usize) -> f64 {
        self.eps
    }

    #[inline]
    fn with_partials(value: f64, partials: &[f64]) -> Self {
        Dual64::new(value, partials.first().copied().unwrap_or(0.0))
    }
}

impl<const N: usize> Scalar for DualSVec64<N> {
    const PARTIALS: usize = N;

    #[inline]
    fn partial(&self, i: usize) -> f64 {
        self.eps.0.as_ref().map_or(0.0, |e| e[i])
    }

    #[inline]
    fn with_partials(value: f64, partials: &[f64]) -> Self {
        assert!(
            partials.len() <= N,
            "{} partials for a {N}-wide dual",
            partials.len()
        );
        if partials.iter().all(|&d| d == 0.0) {
            return Self::from(value);
        }
        let mut eps = nalgebra::SVector::<f64, N>::zeros();
        eps.as_mut_slice()[..partials.len()].copy_from_slice(partials);
        DualSVec64::new(value, num_dual::Derivative::some(eps))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partials_round_trip_through_every_scalar() {
        let d = Dual64::with_partials(2.0, &[3.0]);
        assert_eq!((d.value(), d.partial(0)), (2.0, 3.0));
        let v = DualSVec64::<4>::with_partials(1.5, &[1.0, 0.0, -2.0]);
        assert_eq!(v.value(), 1.5);
        assert_eq!(
            [v.partial(0), v.partial(1), v.partial(2), v.partial(3)],
            [1.0, 0.0, -2.0, 0.0]
        );
        let z = DualSVec64::<4>::constant(7.0);
        assert_eq!((z.value(), z.partial(3)), (7.0, 0.0));
        assert_eq!(<f64 as Scalar>::with_partials(4.0, &[]), 4.0);
    }

    #[test]
    fn partials_follow_the_chain_rule() {
        // d/dx sin(x) * x at x = 0.3 is cos(x) x + sin(x).
        let x = DualSVec64::<2>::with_partials(0.3, &[1.0, 0.0]);
        let y = x.sin() * x;
        assert!((y.partial(0) - (0.3f64.cos() * 0.3 + 0.3f64.sin())).abs() < 1e-15);
        assert_eq!(y.partial(1), 0.0);
    }
}
