//! Solving the torn algebraic loops of generated models.
//!
//! The macro tears every algebraic loop: given values of a few *tearing
//! variables*, the other unknowns of the loop follow equation by equation,
//! and the remaining *residual equations* must vanish. Generated code
//! describes each loop as a [`TornBlock`] (the residuals as a function
//! generic over the scalar) and calls [`solve_linear`] or
//! [`solve_nonlinear`] on it.
//!
//! Nonlinear loops are solved by a damped Newton method in `f64` from the
//! `start` values, with the Jacobian from one dual-number evaluation per
//! iteration; then one Newton step is taken in the caller's scalar type.
//! At the converged solution that step leaves the value unchanged (to
//! rounding) and gives the derivative parts `−J⁻¹·∂r/∂p·ṗ` exactly: the
//! implicit function theorem, without iterating in dual numbers.
//!
//! Nothing here allocates: sizes are const generics, and the linear
//! systems are solved by the array variant of the runtime's one LU
//! factorisation, [`LuArray`].
//!
//! The Newton iterations are counted per thread ([`newton_stats`]): a
//! simulation runs on one thread, so the solver reads the difference over
//! a solve into its [`crate::Stats`], and simulations on other threads
//! (parallel tests, chunked gradients) do not disturb the count.

use crate::autodiff::{Lane, forward_vjp};
use crate::linalg::lu::{LuArray, Singular};
use crate::{ModelError, Scalar};
use num_dual::DualSVec64;
use std::cell::Cell;
use std::convert::Infallible;

/// One torn algebraic loop of a generated model, evaluated in the model's
/// scalar `T`.
///
/// `N` tearing variables, `M` known inputs (states, parameters and results
/// of earlier blocks), `I` inner unknowns solved in sequence. A loop that
/// contains an ANN slot also reads the slot weights, which are not among
/// the known inputs (their number is chosen at run time): the Newton
/// iteration evaluates the loop in its own dual type with the weights by
/// value ([`TornBlock::residuals`]), and the final step in `T` with their
/// derivative parts ([`TornBlock::residuals_exact`]).
pub trait TornBlock<T: Scalar, const N: usize, const M: usize, const I: usize> {
    /// The block's index in [`crate::Structure::blocks`], for errors.
    const BLOCK: usize;
    /// The names of the tearing variables, for errors.
    const TEARING: [&'static str; N];

    /// The residuals for given tearing variables `tear`, writing the inner
    /// unknowns that follow from them to `inner`; slot weights enter by
    /// value only.
    fn residuals<U: Scalar>(
        &self,
        time: U,
        known: &[U; M],
        tear: &[U; N],
        inner: &mut [U; I],
    ) -> [U; N];

    /// The residuals in the model's scalar, slot weights with their
    /// derivative parts (for a loop without slots, [`TornBlock::residuals`]).
    fn residuals_exact(
        &self,
        time: T,
        known: &[T; M],
        tear: &[T; N],
        inner: &mut [T; I],
    ) -> [T; N] {
        self.residuals(time, known, tear, inner)
    }

    /// The residuals with the slot weights given in the evaluation's own
    /// scalar, for the vector–Jacobian product of the loop ([`torn_vjp`]),
    /// which differentiates through them. A loop without slots ignores
    /// `weights`; a loop with slots overrides this.
    fn residuals_weighted<U: Scalar>(
        &self,
        weights: &[U],
        time: U,
        known: &[U; M],
        tear: &[U; N],
        inner: &mut [U; I],
    ) -> [U; N] {
        let _ = weights;
        self.residuals(time, known, tear, inner)
    }

    /// The starting point of the Newton iteration (the `start` values of
    /// the tearing variables, `0` where none is given), from the real
    /// parts of the known inputs.
    fn start(&self, known: &[f64; M]) -> [f64; N];
}

/// Maximal number of Newton iterations before a loop counts as not converged.
pub const MAX_ITERATIONS: u32 = 50;

/// Counters of the Newton iterations of one thread, for reports and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NewtonStats {
    /// Nonlinear loops solved (calls of [`solve_nonlinear`] that converged).
    pub solves: u64,
    /// Newton iterations (Jacobian evaluations) over all of them.
    pub iterations: u64,
    /// The most iterations one solve needed.
    pub max_iterations: u64,
}

thread_local! {
    static STATS: Cell<NewtonStats> = const {
        Cell::new(NewtonStats {
            solves: 0,
            iterations: 0,
            max_iterations: 0,
        })
    };
}

/// The Newton statistics of the calling thread since it started (or since
/// its last [`reset_newton_stats`]).
pub fn newton_stats() -> NewtonStats {
    STATS.with(Cell::get)
}

/// Sets the calling thread's Newton statistics back to zero.
pub fn reset_newton_stats() {
    STATS.with(|s| s.set(NewtonStats::default()));
}

/// Counts one converged solve of `iterations` Newton iterations.
fn record(iterations: u64) {
    STATS.with(|s| {
        let old = s.get();
        s.set(NewtonStats {
            solves: old.solves + 1,
            iterations: old.iterations + iterations,
            max_iterations: old.max_iterations.max(iterations),
        });
    });
}

fn not_converged<B, T, const N: usize, const M: usize, const I: usize>(
    residual_norm: f64,
) -> ModelError
where
    B: TornBlock<T, N, M, I>,
    T: Scalar,
{
    ModelError::LoopNotConverged {
        block: B::BLOCK,
        tearing_variables: B::TEARING.to_vec(),
        residual_norm,
    }
}

/// The error of a singular iteration matrix at the tearing values `at`
/// (none for a linear block, whose matrix is the same everywhere):
/// `singular.column` is the column without a pivot, the tearing variable
/// whose column depends on those before it.
fn singular<B, T, const N: usize, const M: usize, const I: usize>(
    singular: Singular,
    at: &[f64],
) -> ModelError
where
    B: TornBlock<T, N, M, I>,
    T: Scalar,
{
    ModelError::SingularLoop {
        block: B::BLOCK,
        tearing_variables: B::TEARING.to_vec(),
        dependent: B::TEARING[singular.column],
        at: at.to_vec(),
    }
}

/// Solves a block whose residuals are affine in the tearing variables:
/// `N + 1` evaluations in the caller's scalar give `r(t) = A·t + b`, then
/// `A·t = −b` is solved by an LU factorisation in `T` (exact dual parts).
///
/// Returns the tearing variables and the inner unknowns.
pub fn solve_linear<B, T, const N: usize, const M: usize, const I: usize>(
    block: &B,
    time: T,
    known: &[T; M],
) -> Result<([T; N], [T; I]), ModelError>
where
    B: TornBlock<T, N, M, I>,
    T: Scalar,
{
    let mut inner = [T::zero(); I];
    let mut tear = [T::zero(); N];
    let mut b = block.residuals_exact(time, known, &tear, &mut inner);
    let mut a = [[T::zero(); N]; N];
    for j in 0..N {
        tear[j] = T::one();
        let r = block.residuals_exact(time, known, &tear, &mut inner);
        tear[j] = T::zero();
        for i in 0..N {
            a[i][j] = r[i] - b[i];
        }
    }
    for bi in &mut b {
        *bi = -*bi;
    }
    match LuArray::factor(a) {
        Ok(lu) => lu.solve(&mut b),
        Err(e) => return Err(singular::<B, T, N, M, I>(e, &[])),
    }
    let r = block.residuals_exact(time, known, &b, &mut inner);
    let res = norm(&r.map(|v| v.value()));
    if !res.is_finite() {
        return Err(not_converged::<B, T, N, M, I>(res));
    }
    Ok((b, inner))
}

/// Solves a nonlinear block by damped Newton in `f64` from
/// [`TornBlock::start`], then one Newton step in `T` for exact dual parts.
///
/// Converged means a full Newton step smaller than `1e-10·(1 + |t|)` in
/// every tearing variable; otherwise, after [`MAX_ITERATIONS`], or on a
/// singular Jacobian or a non-finite residual, the error names the block,
/// its tearing variables and the residual norm reached.
pub fn solve_nonlinear<B, T, const N: usize, const M: usize, const I: usize>(
    block: &B,
    time: T,
    known: &[T; M],
) -> Result<([T; N], [T; I]), ModelError>
where
    B: TornBlock<T, N, M, I>,
    T: Scalar,
{
    let known_f = known.map(|k| k.value());
    let known_d = known_f.map(DualSVec64::<N>::from);
    let time_d = DualSVec64::<N>::from(time.value());
    let mut inner_d = [DualSVec64::<N>::from(0.0); I];
    // Residuals and Jacobian at `t`.
    let mut eval = |t: &[f64; N]| {
        let mut seeded = [DualSVec64::<N>::from(0.0); N];
        for j in 0..N {
            let mut unit = [0.0; N];
            unit[j] = 1.0;
            seeded[j] = DualSVec64::<N>::with_partials(t[j], &unit);
        }
        let r = block.residuals(time_d, &known_d, &seeded, &mut inner_d);
        let jac: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| r[i].partial(j)));
        (r.map(|v| v.value()), jac)
    };
    let mut t = block.start(&known_f);
    let (mut r, mut jac) = eval(&t);
    let mut iterations = 0u64;
    let converged = loop {
        let r_norm = norm(&r);
        if !r_norm.is_finite() || iterations >= u64::from(MAX_ITERATIONS) {
            return Err(not_converged::<B, T, N, M, I>(r_norm));
        }
        iterations += 1;
        let mut step = r;
        match LuArray::factor(jac) {
            Ok(lu) => lu.solve(&mut step),
            Err(e) => return Err(singular::<B, T, N, M, I>(e, &t)),
        }
        let small = (0..N).all(|j| step[j].abs() <= 1e-10 * (1.0 + t[j].abs()));
        // Damping: halve the step until the residual norm decreases (a
        // step this small is taken whole: the iteration has converged).
        let mut lambda = 1.0;
        loop {
            let mut trial = t;
            for j in 0..N {
                trial[j] -= lambda * step[j];
            }
            let (r_trial, jac_trial) = eval(&trial);
            let n_trial = norm(&r_trial);
            if small || (n_trial.is_finite() && n_trial < r_norm) || lambda < 1e-3 {
                (t, r, jac) = (trial, r_trial, jac_trial);
                break;
            }
            lambda *= 0.5;
        }
        if small {
            break t;
        }
    };
    record(iterations);
    // One Newton step in T at the solution, with the f64 Jacobian there.
    let mut inner = [T::zero(); I];
    let tear_t = converged.map(T::from);
    let mut step = block.residuals_exact(time, known, &tear_t, &mut inner);
    match LuArray::factor(jac) {
        Ok(lu) => lu.solve(&mut step),
        Err(e) => return Err(singular::<B, T, N, M, I>(e, &converged)),
    }
    let mut tear = tear_t;
    for j in 0..N {
        tear[j] -= step[j];
    }
    block.residuals_exact(time, known, &tear, &mut inner);
    Ok((tear, inner))
}

/// The vector–Jacobian product of a solved loop, by the implicit function
/// theorem: the outputs are the tearing variables `t`, with `r(t, k, w) = 0`,
/// and the inner unknowns `g(t, k, w)`, for the known inputs `k` and the
/// slot weights `w` (`&[]` for a loop without slots).
///
/// With `J = ∂r/∂t` at the converged `tear`: `u = t̄ + (∂g/∂t)ᵀ·ḡ`, one
/// transposed solve `Jᵀ·λ = u`, then `k̄ = (∂g/∂k)ᵀ·ḡ − (∂r/∂k)ᵀ·λ` is
/// returned and `w̄ += (∂g/∂w)ᵀ·ḡ − (∂r/∂w)ᵀ·λ` added to `weights_bar`. The
/// Jacobian in `t` takes one `N`-lane dual evaluation; the product in
/// `(k, w)` forward mode by chunks of eight. A singular `J` at the
/// solution is [`ModelError::SingularLoop`].
#[doc(hidden)]
#[allow(clippy::too_many_arguments)]
pub fn torn_vjp<B, const N: usize, const M: usize, const I: usize>(
    block: &B,
    time: f64,
    known: &[f64; M],
    tear: &[f64; N],
    weights: &[f64],
    (tear_bar, inner_bar): (&[f64; N], &[f64; I]),
    weights_bar: &mut [f64],
) -> Result<[f64; M], ModelError>
where
    B: TornBlock<f64, N, M, I>,
{
    type D<const N: usize> = DualSVec64<N>;
    let seeded: [D<N>; N] = std::array::from_fn(|j| {
        let mut unit = [0.0; N];
        unit[j] = 1.0;
        D::<N>::with_partials(tear[j], &unit)
    });
    let mut inner = [D::<N>::from(0.0); I];
    let r = block.residuals(
        D::<N>::from(time),
        &known.map(D::<N>::from),
        &seeded,
        &mut inner,
    );
    let mut lambda: [f64; N] = std::array::from_fn(|j| {
        tear_bar[j]
            + (0..I)
                .map(|i| inner[i].partial(j) * inner_bar[i])
                .sum::<f64>()
    });
    let transposed: [[f64; N]; N] =
        std::array::from_fn(|i| std::array::from_fn(|j| r[j].partial(i)));
    match LuArray::factor(transposed) {
        Ok(lu) => lu.solve(&mut lambda),
        Err(e) => return Err(singular::<B, f64, N, M, I>(e, tear)),
    }
    let y_bar: Vec<f64> = lambda
        .iter()
        .map(|l| -l)
        .chain(inner_bar.iter().copied())
        .collect();
    let mut known_bar = [0.0; M];
    let eval = |k: &[Lane], w: &[Lane], y: &mut [Lane]| {
        let k: &[Lane; M] = k.try_into().expect("M known inputs");
        let mut inner = [Lane::from(0.0); I];
        let r = block.residuals_weighted(w, Lane::from(time), k, &tear.map(Lane::from), &mut inner);
        y[..N].copy_from_slice(&r);
        y[N..].copy_from_slice(&inner);
        Ok::<(), Infallible>(())
    };
    let Ok(()) = forward_vjp(
        (known, weights),
        &y_bar,
        (&mut known_bar, weights_bar),
        eval,
    );
    Ok(known_bar)
}

/// The largest absolute value (infinite if any is NaN).
fn norm<const N: usize>(r: &[f64; N]) -> f64 {
    r.iter().fold(0.0, |m: f64, v| {
        if v.is_nan() {
            f64::INFINITY
        } else {
            m.max(v.abs())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    /// `t0² + t1 = k0`, `t0 − t1 = k1`, inner `t0 · t1`.
    struct Quadratic;
    impl<T: Scalar> TornBlock<T, 2, 2, 1> for Quadratic {
        const BLOCK: usize = 3;
        const TEARING: [&'static str; 2] = ["a", "b"];
        fn residuals<U: Scalar>(
            &self,
            _time: U,
            known: &[U; 2],
            tear: &[U; 2],
            inner: &mut [U; 1],
        ) -> [U; 2] {
            inner[0] = tear[0] * tear[1];
            [
                tear[0] * tear[0] + tear[1] - known[0],
                tear[0] - tear[1] - known[1],
            ]
        }
        fn start(&self, _known: &[f64; 2]) -> [f64; 2] {
            [1.0, 1.0]
        }
    }

    /// `t = k0 + 2`, `t · k1 = 0`: linear, and singular when `k1 = 0`.
    struct Affine;
    impl<T: Scalar> TornBlock<T, 1, 2, 0> for Affine {
        const BLOCK: usize = 0;
        const TEARING: [&'static str; 1] = ["t"];
        fn residuals<U: Scalar>(
            &self,
            _time: U,
            known: &[U; 2],
            tear: &[U; 1],
            _inner: &mut [U; 0],
        ) -> [U; 1] {
            [tear[0] * known[1] - (known[0] + U::from(2.0)) * known[1]]
        }
        fn start(&self, _known: &[f64; 2]) -> [f64; 1] {
            [0.0]
        }
    }

    /// `t³ + w·t = k0` with a weight `w` outside the known inputs, as a
    /// loop with an ANN slot has.
    struct Weighted<'a, T>(&'a [T]);
    impl<T: Scalar> TornBlock<T, 1, 1, 0> for Weighted<'_, T> {
        const BLOCK: usize = 1;
        const TEARING: [&'static str; 1] = ["t"];
        fn residuals<U: Scalar>(
            &self,
            _time: U,
            known: &[U; 1],
            tear: &[U; 1],
            _inner: &mut [U; 0],
        ) -> [U; 1] {
            let w = U::constant(self.0[0].value());
            [tear[0].powi(3) + w * tear[0] - known[0]]
        }
        fn residuals_exact(
            &self,
            _time: T,
            known: &[T; 1],
            tear: &[T; 1],
            _inner: &mut [T; 0],
        ) -> [T; 1] {
            [tear[0].powi(3) + self.0[0] * tear[0] - known[0]]
        }
        fn start(&self, _known: &[f64; 1]) -> [f64; 1] {
            [1.0]
        }
    }

    #[test]
    fn weights_outside_the_known_inputs_get_their_dual_parts_in_the_final_step() {
        // t = 2 at w = 3, k0 = 14; dt/dw = -t / (3t² + w) = -2/15.
        let w = [Dual64::new(3.0, 1.0)];
        let (t, _) =
            solve_nonlinear(&Weighted(&w), Dual64::from(0.0), &[Dual64::from(14.0)]).unwrap();
        assert!((t[0].re - 2.0).abs() < 1e-14);
        assert!((t[0].eps + 2.0 / 15.0).abs() < 1e-14, "{}", t[0].eps);
    }

    #[test]
    fn newton_converges_and_the_dual_parts_follow_the_implicit_function_theorem() {
        // With k1 = 0: t0 = t1 and t0² + t0 = k0.
        let k0 = Dual64::new(6.0, 1.0);
        let (t, inner) =
            solve_nonlinear(&Quadratic, Dual64::from(0.0), &[k0, Dual64::from(0.0)]).unwrap();
        assert!((t[0].re - 2.0).abs() < 1e-14 && (t[1].re - 2.0).abs() < 1e-14);
        // d t0 / d k0 = 1 / (2 t0 + 1) = 0.2
        assert!((t[0].eps - 0.2).abs() < 1e-14, "{}", t[0].eps);
        assert!((inner[0].re - 4.0).abs() < 1e-13);
        assert!((inner[0].eps - 0.8).abs() < 1e-13, "{}", inner[0].eps);
    }

    #[test]
    fn non_convergence_names_the_block() {
        // t0² + t1 = −10 with t0 = t1: no real solution.
        let err = solve_nonlinear(&Quadratic, 0.0, &[-10.0, 0.0]).unwrap_err();
        match err {
            ModelError::LoopNotConverged {
                block,
                tearing_variables,
                residual_norm,
            } => {
                assert_eq!(block, 3);
                assert_eq!(tearing_variables, vec!["a", "b"]);
                assert!(residual_norm > 1.0);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn linear_blocks_are_solved_in_the_callers_scalar() {
        let k0 = Dual64::new(1.0, 1.0);
        let (t, _) = solve_linear(&Affine, Dual64::from(0.0), &[k0, Dual64::from(4.0)]).unwrap();
        assert_eq!((t[0].re, t[0].eps), (3.0, 1.0));
        let err = solve_linear(&Affine, 0.0, &[1.0, 0.0]).unwrap_err();
        assert_eq!(
            err,
            ModelError::SingularLoop {
                block: 0,
                tearing_variables: vec!["t"],
                dependent: "t",
                at: Vec::new(),
            }
        );
        assert!(err.to_string().contains("has a singular matrix"), "{err}");
    }

    /// A Newton iteration that meets a singular Jacobian says so, with the
    /// values where it happened, instead of "did not converge".
    #[test]
    fn a_singular_iteration_matrix_names_the_point() {
        // t0 = t1 and t0² + t0 = k0: the Jacobian is singular at t0 = −1/2.
        struct FromKink;
        impl<T: Scalar> TornBlock<T, 2, 2, 1> for FromKink {
            const BLOCK: usize = 3;
            const TEARING: [&'static str; 2] = ["a", "b"];
            fn residuals<U: Scalar>(&self, t: U, k: &[U; 2], x: &[U; 2], i: &mut [U; 1]) -> [U; 2] {
                <Quadratic as TornBlock<T, 2, 2, 1>>::residuals(&Quadratic, t, k, x, i)
            }
            fn start(&self, _known: &[f64; 2]) -> [f64; 2] {
                [-0.5, -0.5]
            }
        }
        let err = solve_nonlinear(&FromKink, 0.0, &[6.0, 0.0]).unwrap_err();
        let ModelError::SingularLoop { dependent, at, .. } = &err else {
            panic!("{err:?}")
        };
        assert_eq!(at, &[-0.5, -0.5]);
        assert!(["a", "b"].contains(dependent));
        let text = err.to_string();
        assert!(text.starts_with("the algebraic loop of block 3 (tearing variables a, b) has a singular iteration matrix at a = -0.5, b = -0.5"), "{text}");
        assert!(
            text.contains("a `start` value away from this point"),
            "{text}"
        );
    }

    #[test]
    fn iterations_are_counted_per_thread() {
        reset_newton_stats();
        solve_nonlinear(&Quadratic, 0.0, &[6.0, 0.0]).unwrap();
        let here = newton_stats();
        assert_eq!(here.solves, 1);
        assert!(here.iterations >= 2 && here.iterations == here.max_iterations);
        // Another thread counts its own solves only.
        let there = std::thread::spawn(|| {
            solve_nonlinear(&Quadratic, 0.0, &[6.0, 0.0]).unwrap();
            solve_nonlinear(&Quadratic, 0.0, &[12.0, 0.0]).unwrap();
            newton_stats()
        })
        .join()
        .unwrap();
        assert_eq!(there.solves, 2);
        assert_eq!(newton_stats(), here);
        // Failed solves are not counted as solves.
        assert!(solve_nonlinear(&Quadratic, 0.0, &[-10.0, 0.0]).is_err());
        assert_eq!(newton_stats(), here);
    }
}
