//! The built-in functions of the modeling language, generic over [`Scalar`].
//!
//! Generated code calls these by path (`::modia_runtime::math::sin(x)`), so it
//! needs no trait imports in the user's scope. Branching functions (`abs`,
//! `sign`, `min`, `max`) decide on real parts and pass derivative parts
//! through the chosen branch.

use crate::Scalar;

macro_rules! unary {
    ($($(#[$doc:meta])* $name:ident => $method:ident;)*) => {$(
        $(#[$doc])*
        #[inline(always)]
        pub fn $name<T: Scalar>(x: T) -> T {
            x.$method()
        }
    )*};
}

unary! {
    /// Sine.
    sin => sin;
    /// Cosine.
    cos => cos;
    /// Tangent.
    tan => tan;
    /// Arcsine.
    asin => asin;
    /// Arccosine.
    acos => acos;
    /// Arctangent.
    atan => atan;
    /// Hyperbolic sine.
    sinh => sinh;
    /// Hyperbolic cosine.
    cosh => cosh;
    /// Hyperbolic tangent.
    tanh => tanh;
    /// Exponential.
    exp => exp;
    /// Natural logarithm.
    ln => ln;
    /// Square root.
    sqrt => sqrt;
}

/// Sine and cosine of the same argument, `(sin(x), cos(x))`, computed
/// together.
///
/// Generated code calls this where a model needs both; the results are
/// exactly those of [`sin`] and [`cos`], for dual numbers with the sine and
/// cosine of the real part evaluated once.
#[inline(always)]
pub fn sin_cos<T: Scalar>(x: T) -> (T, T) {
    x.sin_cos()
}

/// Four-quadrant arctangent of `y / x`.
#[inline(always)]
pub fn atan2<T: Scalar>(y: T, x: T) -> T {
    y.atan2(x)
}

/// Absolute value; at zero the derivative parts pass unchanged.
#[inline(always)]
pub fn abs<T: Scalar>(x: T) -> T {
    if x.value() < 0.0 { -x } else { x }
}

/// Sign: −1, 0 or 1 (with zero derivative).
#[inline(always)]
pub fn sign<T: Scalar>(x: T) -> T {
    let v = x.value();
    T::from(if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    })
}

/// The smaller of two numbers by real part (the first on a tie).
#[inline(always)]
pub fn min<T: Scalar>(a: T, b: T) -> T {
    if b.value() < a.value() { b } else { a }
}

/// The larger of two numbers by real part (the first on a tie).
#[inline(always)]
pub fn max<T: Scalar>(a: T, b: T) -> T {
    if b.value() > a.value() { b } else { a }
}

/// `x` to a constant real power.
#[inline(always)]
pub fn powf<T: Scalar>(x: T, n: f64) -> T {
    x.powf(n)
}

/// `x` to a power that is itself an expression of the model.
#[inline(always)]
pub fn pow<T: Scalar>(x: T, n: T) -> T {
    // A constant exponent avoids `ln(x)`, so negative bases with integral
    // exponents stay finite.
    let constant = (0..T::PARTIALS).all(|i| n.partial(i) == 0.0);
    if constant {
        x.powf(n.value())
    } else {
        x.powd(n)
    }
}

/// `x` to an integer power.
#[inline(always)]
pub fn powi<T: Scalar>(x: T, n: i32) -> T {
    x.powi(n)
}

/// The real part, used for conditions of `if` expressions.
#[inline(always)]
pub fn value<T: Scalar>(x: T) -> f64 {
    x.value()
}

/// A user's function called in an equation, with its arguments as a
/// tuple: generated code calls user functions through [`user_fn`], so that
/// a function that is not generic over the scalar is reported at the call
/// in the equation, with what to write instead.
#[doc(hidden)]
#[diagnostic::on_unimplemented(
    message = "`{Self}` cannot be called in a model's equations: it is not generic over the scalar type",
    label = "called in an equation here",
    note = "equations run in `f64` and in dual numbers (for sensitivities), so a user function must be generic: `fn f<T: Scalar>(x: T, ..) -> T`, with `use modia_runtime::Scalar;`"
)]
pub trait UserFn<T, Args> {
    /// Calls the function.
    fn call_with(&self, args: Args) -> T;
}

macro_rules! user_fn_arities {
    ($(($($a:ident),+))*) => {$(
        impl<T, F: Fn($(user_fn_arities!(@t $a)),+) -> T> UserFn<T, ($(user_fn_arities!(@t $a),)+)> for F {
            #[inline(always)]
            fn call_with(&self, ($($a,)+): ($(user_fn_arities!(@t $a),)+)) -> T {
                self($($a),+)
            }
        }
    )*};
    (@t $a:ident) => { T };
}

user_fn_arities! {
    (a)
    (a, b)
    (a, b, c)
    (a, b, c, d)
    (a, b, c, d, e)
    (a, b, c, d, e, f)
    (a, b, c, d, e, f, g)
    (a, b, c, d, e, f, g, h)
}

/// Calls the user function `f` with `args`, a tuple of one to eight
/// scalars (generated code calls functions of other arities directly).
/// Generated code names the scalar type `T` (`user_fn::<T, _, _>`), so
/// that a function of another type fails the bound rather than fixing `T`.
#[doc(hidden)]
#[inline(always)]
pub fn user_fn<T, A, F: UserFn<T, A>>(f: F, args: A) -> T {
    f.call_with(args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn d(x: f64) -> Dual64 {
        Dual64::new(x, 1.0)
    }

    #[test]
    fn branching_functions_follow_the_real_part() {
        assert_eq!(abs(d(-2.0)), Dual64::new(2.0, -1.0));
        assert_eq!(abs(d(3.0)), Dual64::new(3.0, 1.0));
        assert_eq!(sign(d(-0.1)), Dual64::new(-1.0, 0.0));
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(min(d(1.0), Dual64::new(0.5, 7.0)), Dual64::new(0.5, 7.0));
        assert_eq!(max(d(1.0), Dual64::new(0.5, 7.0)), d(1.0));
    }

    #[test]
    fn powers_have_the_right_derivatives() {
        // d/dx x^2.5 = 2.5 x^1.5; d/dn 2^n = ln 2 · 2^n.
        let x = powf(d(4.0), 2.5);
        assert!((x.re - 32.0).abs() < 1e-12 && (x.eps - 2.5 * 8.0).abs() < 1e-12);
        let y = pow(Dual64::new(2.0, 0.0), d(3.0));
        assert!((y.re - 8.0).abs() < 1e-12 && (y.eps - 8.0 * 2f64.ln()).abs() < 1e-12);
        assert_eq!(pow(3.0, 2.0), 9.0);
        assert_eq!(powi(d(3.0), 2), Dual64::new(9.0, 6.0));
    }

    #[test]
    fn sin_cos_is_exactly_sin_and_cos() {
        use num_dual::DualSVec64;
        for x in [-2.5, 0.0, 0.3, 1.7, 100.0] {
            assert_eq!(sin_cos(x), (sin(x), cos(x)));
            assert_eq!(sin_cos(d(x)), (sin(d(x)), cos(d(x))));
            let v = DualSVec64::<3>::with_partials(x, &[1.0, -0.5, 2.0]);
            assert_eq!(sin_cos(v), (sin(v), cos(v)));
        }
        let (s, c) = sin_cos(d(0.4));
        assert_eq!((s.eps, c.eps), (0.4f64.cos(), -0.4f64.sin()));
    }

    #[test]
    fn elementary_functions_match_f64() {
        for x in [0.1, 0.7, 1.3] {
            assert_eq!(sin(x), x.sin());
            assert_eq!(ln(x), x.ln());
            assert_eq!(atan2(x, 0.5), x.atan2(0.5));
            assert!((tanh(d(x)).eps - (1.0 - x.tanh().powi(2))).abs() < 1e-14);
        }
    }
}
