//! The built-in functions of the modeling language, generic over [`Scalar`].
//!
//! Generated code calls these by path (`::modia_runtime::__private::sin(x)`,
//! see [`crate::__private`]), so it needs no trait imports in the user's scope. Branching functions (`abs`,
//! `sign`, `min`, `max`) decide on real parts and pass derivative parts
//! through the chosen branch; the piecewise constant ones (`sign`, `floor`,
//! `ceil`) have zero derivative parts.
//!
//! Every function is finite wherever its true value and slope are finite,
//! for every [`Scalar`]: where num-dual's rule overflows in an intermediate
//! (`tanh` as `sinh / cosh`, `powf` and `powi` through `x^(n-3)`, `atan2`
//! through `y / x`), the function computes its value and slope in `f64` and
//! applies the chain rule itself ([`with_slope`]). Where the true value
//! overflows (`exp`, `sinh`, `cosh` beyond about 710) the result is an
//! infinity, which the solvers report by name, with infinite partials in
//! the directions the argument moves in and zero ones elsewhere (num-dual:
//! `0 · inf`, NaN). At a vertical tangent
//! (`sqrt(0)`, `powf(0, 0.5)`, `asin(1)`, `ln(0)`) the slope is infinite, as it is
//! mathematically: a direction in which the argument moves gets an infinite
//! derivative, one in which it does not a zero one. Outside a function's
//! domain (`sqrt(-1)`, `ln(-1)`, `asin(2)`, `pow(-2, n)` with `n` an
//! expression that has derivative parts) the result is NaN.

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
    /// Arctangent.
    atan => atan;
}

/// `f(x)` for a first-order `x`, from the value `f(x.value())` and the slope
/// `f'(x.value())` computed in `f64` (only where `x` has derivative parts,
/// so plain `f64` code pays for the value alone): the value exactly as given, each
/// derivative part of `x` times the slope (a zero part stays zero, also for
/// an infinite slope).
///
/// The functions below use it where num-dual's own rule would overflow in
/// an intermediate although value and slope are finite.
#[inline(always)]
pub(crate) fn with_slope<T: Scalar>(x: T, value: f64, slope: impl FnOnce() -> f64) -> T {
    if T::PARTIALS == 0 {
        return T::from(value);
    }
    let slope = slope();
    if slope.is_finite() {
        // `x - x.value()` carries the derivative parts with a zero value.
        T::from(value) + (x - T::from(x.value())) * slope
    } else {
        // Rare (a vertical tangent or an overflowing slope): part by part,
        // so that the value stays exact and `0 · inf` does not become NaN.
        let partials: Vec<f64> = (0..T::PARTIALS)
            .map(|i| {
                let d = x.partial(i);
                if d == 0.0 { 0.0 } else { d * slope }
            })
            .collect();
        T::with_partials(value, &partials)
    }
}

/// Hyperbolic sine (±inf with an infinite slope beyond about 710, where
/// the true value overflows).
#[inline(always)]
pub fn sinh<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.sinh(), || v.cosh())
}

/// Hyperbolic cosine (inf with an infinite slope beyond about 710).
#[inline(always)]
pub fn cosh<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.cosh(), || v.sinh())
}

/// Exponential (inf with an infinite slope beyond about 709.8, 0 with a
/// zero slope below about -745).
#[inline(always)]
pub fn exp<T: Scalar>(x: T) -> T {
    let e = x.value().exp();
    with_slope(x, e, || e)
}

/// Hyperbolic tangent, with slope `1 / cosh²(x)`: ±1 with a zero slope at
/// large `|x|` (num-dual's `sinh / cosh` is NaN beyond about 355).
#[inline(always)]
pub fn tanh<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.tanh(), || v.cosh().powi(2).recip())
}

/// Square root, with slope `1 / (2 sqrt(x))`: infinite at 0 (a vertical
/// tangent, see the module documentation), NaN below.
#[inline(always)]
pub fn sqrt<T: Scalar>(x: T) -> T {
    let s = x.value().sqrt();
    with_slope(x, s, || 0.5 / s)
}

/// Natural logarithm, with slope `1 / x` (−inf with an infinite slope at
/// 0, NaN below).
#[inline(always)]
pub fn ln<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.ln(), || v.recip())
}

/// Arcsine, with slope `1 / sqrt(1 - x²)` (infinite at ±1, NaN outside).
#[inline(always)]
pub fn asin<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.asin(), || (1.0 - v * v).recip().sqrt())
}

/// Arccosine, with slope `-1 / sqrt(1 - x²)` (infinite at ±1, NaN outside).
#[inline(always)]
pub fn acos<T: Scalar>(x: T) -> T {
    let v = x.value();
    with_slope(x, v.acos(), || -(1.0 - v * v).recip().sqrt())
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

/// Four-quadrant arctangent of `y / x`, with the partials
/// `(x dy - y dx) / (x² + y²)` (finite on the axes, where num-dual's
/// `atan(y / x)` divides by zero; NaN only at the origin, where the angle
/// has no derivative).
#[inline(always)]
pub fn atan2<T: Scalar>(y: T, x: T) -> T {
    let (yv, xv) = (y.value(), x.value());
    let r = yv.hypot(xv);
    if T::PARTIALS == 0 || r == 0.0 {
        return y.atan2(x);
    }
    let (dy, dx) = ((xv / r) / r, (yv / r) / r);
    T::from(yv.atan2(xv)) + (y - T::from(yv)) * dy - (x - T::from(xv)) * dx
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

/// The largest integer not above the real part (with zero derivative); in
/// an equation, `model!` makes its jumps events (`floor(x)` reads a
/// discrete state), so this is what `noEvent(floor(x))` and `when`
/// clauses evaluate.
#[inline(always)]
pub fn floor<T: Scalar>(x: T) -> T {
    T::from(x.value().floor())
}

/// The smallest integer not below the real part (with zero derivative);
/// events as for [`floor`].
#[inline(always)]
pub fn ceil<T: Scalar>(x: T) -> T {
    T::from(x.value().ceil())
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

/// `x` to a constant real power, with slope `n x^(n-1)` (num-dual's
/// `x^(n-3) x³` overflows for `x` below about 1e-120 or above 1e120 with
/// small `n`); `x^0` is 1 with zero slope.
#[inline(always)]
pub fn powf<T: Scalar>(x: T, n: f64) -> T {
    if n == 0.0 {
        return T::from(1.0);
    }
    let v = x.value();
    with_slope(x, v.powf(n), || n * v.powf(n - 1.0))
}

/// `x` to a power that is itself an expression of the model.
#[inline(always)]
pub fn pow<T: Scalar>(x: T, n: T) -> T {
    // A constant exponent avoids `ln(x)`, so negative bases with integral
    // exponents stay finite. At `x = 0` (with `n > 0`) the partial in `n`,
    // `ln(x) x^n`, tends to 0, and `ln(0)` would make it NaN.
    let constant = (0..T::PARTIALS).all(|i| n.partial(i) == 0.0);
    if constant || (x.value() == 0.0 && n.value() > 0.0) {
        powf(x, n.value())
    } else {
        x.powd(n)
    }
}

/// `x` to an integer power, with slope `n x^(n-1)` (num-dual's
/// `x^(n-3) x³` overflows for negative `n` and small `x`).
#[inline(always)]
pub fn powi<T: Scalar>(x: T, n: i32) -> T {
    if n == 0 {
        return T::from(1.0);
    }
    let v = x.value();
    with_slope(x, v.powi(n), || f64::from(n) * v.powi(n - 1))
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

/// The partials of a user function at `args` (a tuple of one to eight
/// `f64`), from one evaluation in dual numbers with a lane per argument:
/// the generated reverse sweep ([`crate::Model::derivatives_vjp`]) calls
/// it, since a user function's body is opaque to the macro.
#[doc(hidden)]
#[diagnostic::on_unimplemented(
    message = "`{Self}` cannot be differentiated in a model's equations: it is not generic over the scalar type",
    label = "called in an equation here",
    note = "the reverse-mode code of a model takes a user function's partials in dual numbers, so it must be generic: `fn f<T: Scalar>(x: T, ..) -> T`, with `use modia_runtime::Scalar;`"
)]
pub trait UserFnGradient<Args, const K: usize> {
    /// `[∂f/∂a₁, …, ∂f/∂a_K]` at `args`.
    fn gradient(&self, args: Args) -> [f64; K];
}

macro_rules! user_fn_gradients {
    ($($k:literal: ($($i:tt $a:ident),+))*) => {$(
        impl<F: Fn($(user_fn_gradients!(@d $a $k)),+) -> num_dual::DualSVec64<$k>> UserFnGradient<($(user_fn_gradients!(@f $a),)+), $k> for F {
            #[inline]
            fn gradient(&self, ($($a,)+): ($(user_fn_gradients!(@f $a),)+)) -> [f64; $k] {
                let seed = |i: usize, v: f64| {
                    let mut unit = [0.0; $k];
                    unit[i] = 1.0;
                    num_dual::DualSVec64::<$k>::with_partials(v, &unit)
                };
                let y = self($(seed($i, $a)),+);
                std::array::from_fn(|i| y.partial(i))
            }
        }
    )*};
    (@d $a:ident $k:literal) => { num_dual::DualSVec64<$k> };
    (@f $a:ident) => { f64 };
}

user_fn_gradients! {
    1: (0 a)
    2: (0 a, 1 b)
    3: (0 a, 1 b, 2 c)
    4: (0 a, 1 b, 2 c, 3 d)
    5: (0 a, 1 b, 2 c, 3 d, 4 e)
    6: (0 a, 1 b, 2 c, 3 d, 4 e, 5 f)
    7: (0 a, 1 b, 2 c, 3 d, 4 e, 5 f, 6 g)
    8: (0 a, 1 b, 2 c, 3 d, 4 e, 5 f, 6 g, 7 h)
}

/// The partials of the user function `f` at `args` (see [`UserFnGradient`]).
#[doc(hidden)]
#[inline(always)]
pub fn user_fn_gradient<F: UserFnGradient<A, K>, A, const K: usize>(f: F, args: A) -> [f64; K] {
    f.gradient(args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::{Dual64, DualNum, DualSVec64};

    /// A three-direction dual and the seeds of its argument: a zero seed
    /// must give a zero partial, also where the slope is infinite.
    type V = DualSVec64<3>;
    const SEEDS: [f64; 3] = [1.0, 0.0, -2.0];

    /// `got` equals `want` to `tol` relative (exactly for zero and the
    /// infinities; NaN for NaN).
    fn close(what: &str, got: f64, want: f64, tol: f64) {
        let ok = if want.is_finite() {
            (got - want).abs() <= tol * want.abs()
        } else {
            got == want || (got.is_nan() && want.is_nan())
        };
        assert!(ok, "{what}: {got:e}, expected {want:e}");
    }

    /// Checks `$f($x $(, $arg)*)` in `f64`, `Dual64` (seed 1) and
    /// `DualSVec64<3>` (seeds [`SEEDS`]): the value against `$value`, each
    /// partial against `$slope` times its seed, to `$tol` relative.
    macro_rules! check {
        ($f:ident($x:expr $(, $arg:expr)*) = ($value:expr, $slope:expr), $tol:expr) => {{
            let (x, value, slope, tol): (f64, f64, f64, f64) = ($x, $value, $slope, $tol);
            let what = format!("{}({x:e})", stringify!($f));
            close(&what, $f(x $(, $arg)*), value, tol);
            let d = $f(Dual64::new(x, 1.0) $(, $arg)*);
            close(&format!("{what} in Dual64"), d.re, value, tol);
            close(&format!("∂{what} in Dual64"), d.eps, slope, tol);
            let v = $f(V::with_partials(x, &SEEDS) $(, $arg)*);
            close(&format!("{what} in DualSVec64"), v.value(), value, tol);
            for (i, s) in SEEDS.iter().enumerate() {
                let want = if *s == 0.0 { 0.0 } else { slope * s };
                close(&format!("∂{what}[{i}] in DualSVec64"), v.partial(i), want, tol);
            }
        }};
    }

    /// `$f($x)` is NaN in every scalar type.
    macro_rules! outside_domain {
        ($f:ident($x:expr)) => {{
            let x: f64 = $x;
            assert!($f(x).is_nan(), "{}({x})", stringify!($f));
            assert!($f(Dual64::new(x, 1.0)).re.is_nan());
            assert!($f(V::with_partials(x, &SEEDS)).value().is_nan());
        }};
    }

    const TOL: f64 = 1e-15;

    #[test]
    fn tanh_tends_to_one_with_a_zero_slope() {
        // num-dual's sinh / cosh is inf / inf = NaN beyond |x| ≈ 355.
        for x in [400.0, 1e4, 710.0, 1e300] {
            check!(tanh(x) = (1.0, 0.0), 0.0);
            check!(tanh(-x) = (-1.0, 0.0), 0.0);
        }
        // Where the slope is tiny but representable it is 4 e^(-2|x|), not 0.
        check!(tanh(20.0) = (1.0, 4.0 * (-40f64).exp()), 1e-14);
    }

    #[test]
    fn builtins_at_large_arguments_have_their_limits() {
        for x in [400.0, -400.0, 1e4, -1e4] {
            check!(sin(x) = (x.sin(), x.cos()), TOL);
            check!(cos(x) = (x.cos(), -x.sin()), TOL);
            check!(atan(x) = (x.atan(), 1.0 / (1.0 + x * x)), TOL);
            check!(abs(x) = (x.abs(), x.signum()), 0.0);
            outside_domain!(asin(x));
            outside_domain!(acos(x));
            check!(powi(x, 3) = (x * x * x, 3.0 * x * x), TOL);
            check!(powi(x, -2) = (1.0 / (x * x), -2.0 / (x * x * x)), TOL);
            check!(powf(x, 2.0) = (x * x, 2.0 * x), TOL);
        }
        for x in [400.0, 1e4] {
            check!(sqrt(x) = (x.sqrt(), 0.5 / x.sqrt()), TOL);
            check!(ln(x) = (x.ln(), 1.0 / x), TOL);
            check!(powf(x, 2.5) = (x.powf(2.5), 2.5 * x.powf(1.5)), TOL);
            outside_domain!(sqrt(-x));
            outside_domain!(ln(-x));
        }
        // Where the true value overflows, the result is infinite (and the
        // solver names the variable); where it underflows, zero.
        check!(exp(400.0) = (400f64.exp(), 400f64.exp()), TOL);
        check!(exp(-400.0) = ((-400f64).exp(), (-400f64).exp()), TOL);
        check!(exp(1e4) = (f64::INFINITY, f64::INFINITY), 0.0);
        check!(exp(-1e4) = (0.0, 0.0), 0.0);
        check!(sinh(400.0) = (400f64.sinh(), 400f64.cosh()), TOL);
        check!(sinh(-1e4) = (f64::NEG_INFINITY, f64::INFINITY), 0.0);
        check!(cosh(-400.0) = (400f64.cosh(), -(400f64.sinh())), TOL);
        check!(cosh(1e4) = (f64::INFINITY, f64::INFINITY), 0.0);
    }

    #[test]
    fn powers_and_roots_do_not_overflow_in_intermediates() {
        // num-dual computes x^n as x^(n-3) x³: inf or 0 here.
        check!(powf(1e200, 0.5) = (1e100, 0.5e-100), TOL);
        check!(powf(1e-200, 0.5) = (1e-100, 0.5e100), TOL);
        check!(powi(1e-100, -2) = (1e200, -2e300), TOL);
        check!(powi(1e100, -2) = (1e-200, -2e-300), TOL);
        // 1/x overflows for a subnormal x, the slope 1 / (2 sqrt(x)) does not.
        let tiny = 1e-320;
        check!(sqrt(tiny) = (tiny.sqrt(), 0.5 / tiny.sqrt()), TOL);
        // Vertical tangents: an infinite slope where the argument moves,
        // zero where it does not (num-dual: NaN).
        check!(sqrt(0.0) = (0.0, f64::INFINITY), 0.0);
        check!(powf(0.0, 0.5) = (0.0, f64::INFINITY), 0.0);
        check!(powf(0.0, 2.5) = (0.0, 0.0), 0.0);
        check!(powi(0.0, 2) = (0.0, 0.0), 0.0);
        check!(ln(0.0) = (f64::NEG_INFINITY, f64::INFINITY), 0.0);
        check!(asin(1.0) = (1f64.asin(), f64::INFINITY), 0.0);
        check!(acos(-1.0) = ((-1f64).acos(), f64::NEG_INFINITY), 0.0);
        // x^n with a varying exponent at x = 0: both partials tend to 0.
        let y = pow(Dual64::new(0.0, 1.0), Dual64::new(2.5, 1.0));
        assert_eq!((y.re, y.eps), (0.0, 0.0));
        let z = pow(
            V::with_partials(0.0, &[1.0, 0.0, 0.0]),
            V::with_partials(2.5, &[0.0, 1.0, 0.0]),
        );
        assert_eq!([z.value(), z.partial(0), z.partial(1)], [0.0, 0.0, 0.0]);
    }

    #[test]
    fn atan2_is_differentiable_on_the_axes_and_at_large_radii() {
        // ∂atan2(y, x) = (x dy - y dx) / (x² + y²), for y seeded on
        // direction 0 and x on direction 1.
        for (y, x) in [
            (1.0f64, 0.0f64),
            (-3.0, 0.0),
            (0.0, -2.0),
            (1e300, 1e300),
            (400.0, -1e4),
            (1e-300, 1e-300),
        ] {
            let r2 = |a: f64| a / y.hypot(x) / y.hypot(x);
            let v = atan2(
                V::with_partials(y, &[1.0, 0.0]),
                V::with_partials(x, &[0.0, 1.0]),
            );
            let what = format!("atan2({y:e}, {x:e})");
            close(&what, v.value(), y.atan2(x), 0.0);
            close(&format!("∂y {what}"), v.partial(0), r2(x), TOL);
            close(&format!("∂x {what}"), v.partial(1), -r2(y), TOL);
            close(&format!("∂z {what}"), v.partial(2), 0.0, 0.0);
            let d = atan2(Dual64::new(y, 1.0), Dual64::new(x, 0.0));
            close(&format!("∂y {what} in Dual64"), d.eps, r2(x), TOL);
            assert_eq!(atan2(y, x), y.atan2(x));
        }
    }

    #[test]
    fn tanh_slope_is_accurate_at_moderate_arguments() {
        // 1 / cosh²(x) to 30 digits (mpmath): num-dual's sinh / cosh is off
        // by 2.8e-14 relative at 3 and 7e-12 at 6, the slope here by none.
        for (x, sech2) in [
            (3.0, 9.866_037_165_440_19e-3),
            (6.0, 2.457_654_740_533_27e-5),
        ] {
            check!(tanh(x) = (x.tanh(), sech2), TOL);
            check!(tanh(-x) = (-x.tanh(), sech2), TOL);
        }
    }

    #[test]
    fn moderate_arguments_are_unchanged() {
        // Against num-dual's own rules, where they do not overflow.
        fn same(what: &str, new: V, old: V) {
            close(what, new.value(), old.value(), TOL);
            for i in 0..3 {
                close(
                    &format!("∂{what}[{i}]"),
                    new.partial(i),
                    old.partial(i),
                    TOL,
                );
            }
        }
        for x in [-3.0, -1.1, -0.4, -0.05, 0.0, 1e-3, 0.3, 0.9, 2.2, 3.7] {
            let v = V::with_partials(x, &SEEDS);
            if x.abs() <= 1.0 {
                // Beyond, sinh / cosh loses digits to cosh² - sinh² (see below).
                same(&format!("tanh({x})"), tanh(v), v.sinh() / v.cosh());
            }
            same(&format!("sinh({x})"), sinh(v), DualNum::sinh(&v));
            same(&format!("cosh({x})"), cosh(v), DualNum::cosh(&v));
            same(&format!("exp({x})"), exp(v), DualNum::exp(&v));
            let u = V::with_partials(x / 4.0, &SEEDS);
            same(&format!("asin({x} / 4)"), asin(u), DualNum::asin(&u));
            same(&format!("acos({x} / 4)"), acos(u), DualNum::acos(&u));
            same(&format!("powi({x}, 3)"), powi(v, 3), DualNum::powi(&v, 3));
            if x != 0.0 {
                // At 0 num-dual gives NaN, here (inf, inf).
                same(
                    &format!("powi({x}, -3)"),
                    powi(v, -3),
                    DualNum::powi(&v, -3),
                );
            }
            same(
                &format!("powf({x}, 3.0)"),
                powf(v, 3.0),
                DualNum::powf(&v, 3.0),
            );
            let w = V::with_partials(0.7 - x, &[0.5, 1.0, 0.0]);
            same(
                &format!("atan2({x}, ..)"),
                atan2(v, w),
                DualNum::atan2(&v, w),
            );
            if x > 0.0 {
                same(&format!("sqrt({x})"), sqrt(v), DualNum::sqrt(&v));
                same(&format!("ln({x})"), ln(v), DualNum::ln(&v));
                same(
                    &format!("powf({x}, 2.5)"),
                    powf(v, 2.5),
                    DualNum::powf(&v, 2.5),
                );
                same(
                    &format!("powf({x}, -0.5)"),
                    powf(v, -0.5),
                    DualNum::powf(&v, -0.5),
                );
                same(&format!("pow({x}, w)"), pow(v, w), v.powd(w));
            }
        }
    }

    fn d(x: f64) -> Dual64 {
        Dual64::new(x, 1.0)
    }

    #[test]
    fn branching_functions_follow_the_real_part() {
        assert_eq!(abs(d(-2.0)), Dual64::new(2.0, -1.0));
        assert_eq!(abs(d(3.0)), Dual64::new(3.0, 1.0));
        assert_eq!(sign(d(-0.1)), Dual64::new(-1.0, 0.0));
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(floor(Dual64::new(-1.5, 3.0)), Dual64::new(-2.0, 0.0));
        assert_eq!(ceil(Dual64::new(-1.5, 3.0)), Dual64::new(-1.0, 0.0));
        assert_eq!(
            (floor(2.0), ceil(2.0), floor(2.5), ceil(2.5)),
            (2.0, 2.0, 2.0, 3.0)
        );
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
