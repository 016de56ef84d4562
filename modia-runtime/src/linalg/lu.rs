//! A small dense LU factorisation with partial pivoting, generic over the
//! [`Scalar`], for the linear systems of the Rosenbrock methods and of the
//! torn algebraic loops ([`crate::nonlinear`]).
//!
//! `P·A = L·U` is computed in place once ([`Lu::factor`]); every solve
//! ([`Lu::solve`]) then reuses it without allocating. Pivots are chosen on
//! the real parts, so a factorisation in dual numbers takes the same pivots
//! as the one of its values, and its derivative parts are those of `A⁻¹b`.
//! The right-hand side of a solve may be of a different scalar type than the
//! matrix: a factorisation in `f64` solves for dual-number right-hand sides
//! (exact for their values and linear in their derivative parts).
//!
//! [`Lu`] keeps its storage on the heap, for a dimension known at run time;
//! [`LuArray`] is the same factorisation for a dimension `N` known at
//! compile time, in arrays, without any allocation. Both run the one
//! elimination below (`factor_rows`, `solve_rows`).

use crate::Scalar;
use std::fmt;
use std::ops::{Div, Mul};

/// The matrix has a zero (or non-finite) pivot: it is singular to working precision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Singular {
    /// The elimination step (column) at which no usable pivot was found.
    pub column: usize,
}

impl fmt::Display for Singular {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the matrix is singular (no non-zero finite pivot in column {})",
            self.column
        )
    }
}

impl std::error::Error for Singular {}

/// An LU factorisation of an `n×n` matrix with its row permutation.
#[derive(Debug, Clone)]
pub struct Lu<T> {
    n: usize,
    /// `L` (unit lower triangle, below the diagonal) and `U`, row-major.
    lu: Vec<T>,
    /// `perm[k]`: the row swapped with row `k` at elimination step `k`.
    perm: Vec<usize>,
    /// Whether [`Lu::factor`] succeeded last.
    ok: bool,
}

impl<T: Scalar> Lu<T> {
    /// Storage for `n×n` factorisations (the only allocation).
    pub fn new(n: usize) -> Self {
        Lu {
            n,
            lu: vec![T::zero(); n * n],
            perm: vec![0; n],
            ok: false,
        }
    }

    /// Factorises the row-major `n×n` matrix `a` (copied; `a` is untouched).
    #[cfg(test)]
    pub fn factor(&mut self, a: &[T]) -> Result<(), Singular> {
        assert_eq!(a.len(), self.n * self.n, "matrix of the wrong size");
        self.lu.copy_from_slice(a);
        self.factor_in_place()
    }

    /// The internal matrix, to be filled before [`Lu::factor_in_place`]
    /// (saves the copy of [`Lu::factor`]).
    pub fn matrix_mut(&mut self) -> &mut [T] {
        self.ok = false;
        &mut self.lu
    }

    /// Factorises the matrix written through [`Lu::matrix_mut`].
    pub fn factor_in_place(&mut self) -> Result<(), Singular> {
        self.ok = false;
        factor_rows(&mut self.lu, self.n, &mut self.perm)?;
        self.ok = true;
        Ok(())
    }

    /// Solves `A·x = b` in place (`b` becomes `x`) with the last successful
    /// factorisation. Does not allocate.
    ///
    /// # Panics
    /// If there is no successful factorisation, or `b` has the wrong length.
    pub fn solve<U>(&self, b: &mut [U])
    where
        U: Scalar + Mul<T, Output = U> + Div<T, Output = U>,
    {
        assert!(self.ok, "Lu::solve without a successful factorisation");
        assert_eq!(b.len(), self.n, "right-hand side of the wrong size");
        solve_rows(&self.lu, self.n, &self.perm, b);
    }

    /// The factors `L\U` (row-major) and the row interchanges of the last
    /// successful factorisation, to be stored (the Rosenbrock adjoint keeps
    /// them per step) and used by [`solve_transposed`].
    pub(crate) fn factors(&self) -> (&[T], &[usize]) {
        (&self.lu, &self.perm)
    }
}

/// Solves `Aᵀ·x = b` in place (`b` becomes `x`) with the factors `lu` and
/// interchanges `perm` of `P·A = L·U` ([`Lu::factors`]): `Uᵀ·z = b`,
/// `Lᵀ·w = z`, `x = Pᵀ·w`. Does not allocate.
pub(crate) fn solve_transposed(lu: &[f64], perm: &[usize], b: &mut [f64]) {
    let n = b.len();
    debug_assert!(lu.len() == n * n && perm.len() == n);
    // Uᵀ is lower triangular.
    for i in 0..n {
        let mut s = b[i];
        for j in 0..i {
            s -= lu[j * n + i] * b[j];
        }
        b[i] = s / lu[i * n + i];
    }
    // Lᵀ is unit upper triangular.
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= lu[j * n + i] * b[j];
        }
        b[i] = s;
    }
    for (k, &p) in perm.iter().enumerate().rev() {
        b.swap(k, p);
    }
}

/// An LU factorisation of an `N×N` matrix held in arrays: for the small
/// systems of fixed size in generated code, which must not allocate.
#[derive(Debug, Clone, Copy)]
pub struct LuArray<T, const N: usize> {
    /// `L` (unit lower triangle, below the diagonal) and `U`.
    lu: [[T; N]; N],
    /// `perm[k]`: the row swapped with row `k` at elimination step `k`.
    perm: [usize; N],
}

impl<T: Scalar, const N: usize> LuArray<T, N> {
    /// Factorises `a` (taken by value: its storage becomes the factors).
    pub fn factor(mut a: [[T; N]; N]) -> Result<Self, Singular> {
        let mut perm = [0; N];
        factor_rows(a.as_flattened_mut(), N, &mut perm)?;
        Ok(LuArray { lu: a, perm })
    }

    /// Solves `A·x = b` in place (`b` becomes `x`).
    pub fn solve<U>(&self, b: &mut [U; N])
    where
        U: Scalar + Mul<T, Output = U> + Div<T, Output = U>,
    {
        solve_rows(self.lu.as_flattened(), N, &self.perm, b);
    }
}

/// Factorises the row-major `n×n` matrix `a` in place into `L` and `U`,
/// writing the row interchanges to `perm` (length `n`).
fn factor_rows<T: Scalar>(a: &mut [T], n: usize, perm: &mut [usize]) -> Result<(), Singular> {
    debug_assert!(a.len() == n * n && perm.len() == n);
    for k in 0..n {
        let mut p = k;
        let mut best = a[k * n + k].value().abs();
        for i in k + 1..n {
            let v = a[i * n + k].value().abs();
            // `!(best >= v)` also moves away from a NaN pivot.
            if v > best || (best.is_nan() && v.is_finite()) {
                best = v;
                p = i;
            }
        }
        if !(best.is_finite() && best > 0.0) {
            return Err(Singular { column: k });
        }
        perm[k] = p;
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        let pivot = a[k * n + k];
        for i in k + 1..n {
            let l = a[i * n + k] / pivot;
            a[i * n + k] = l;
            if l.value() != 0.0 || T::PARTIALS > 0 {
                for j in k + 1..n {
                    let u = a[k * n + j];
                    a[i * n + j] -= l * u;
                }
            }
        }
    }
    Ok(())
}

/// Solves `A·x = b` in place with the factors of [`factor_rows`].
fn solve_rows<T, U>(a: &[T], n: usize, perm: &[usize], b: &mut [U])
where
    T: Scalar,
    U: Scalar + Mul<T, Output = U> + Div<T, Output = U>,
{
    for (k, &p) in perm.iter().enumerate() {
        b.swap(k, p);
    }
    // Forward substitution with the unit lower triangle.
    for i in 1..n {
        let mut s = b[i];
        for j in 0..i {
            s -= b[j] * a[i * n + j];
        }
        b[i] = s;
    }
    // Back substitution with U.
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= b[j] * a[i * n + j];
        }
        b[i] = s / a[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    fn matvec(a: &[f64], x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
            .collect()
    }

    #[test]
    fn transposed_solves_invert_the_transpose() {
        // Pivoting on a zero corner, and a random 6×6 matrix.
        let mut rng = crate::test_models::Lcg(11);
        for (n, a) in [
            (3, vec![0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 3.0]),
            (6, (0..36).map(|_| rng.next_f64() - 0.5).collect()),
        ] {
            let x: Vec<f64> = (0..n).map(|i| 0.5 * i as f64 - 1.0).collect();
            // b = Aᵀ x
            let mut b: Vec<f64> = (0..n)
                .map(|j| (0..n).map(|i| a[i * n + j] * x[i]).sum())
                .collect();
            let mut lu = Lu::new(n);
            lu.factor(&a).unwrap();
            let (f, perm) = lu.factors();
            solve_transposed(f, perm, &mut b);
            for i in 0..n {
                assert!((b[i] - x[i]).abs() < 1e-13, "n = {n}: {b:?} vs {x:?}");
            }
        }
    }

    #[test]
    fn solves_known_systems_with_pivoting() {
        // A zero in the top-left corner needs a row swap.
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b = matvec(&a, &x);
        let mut lu = Lu::new(3);
        lu.factor(&a).unwrap();
        lu.solve(&mut b);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
        // A random, diagonally weak 7×7 system.
        let mut rng = crate::test_models::Lcg(3);
        let n = 7;
        let a: Vec<f64> = (0..n * n).map(|_| rng.next_f64() - 0.5).collect();
        let x: Vec<f64> = (0..n).map(|i| i as f64 - 3.0).collect();
        let mut b = matvec(&a, &x);
        let mut lu = Lu::new(n);
        lu.factor(&a).unwrap();
        lu.solve(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "{b:?}");
        }
        // 1×1 and the empty system.
        let mut lu = Lu::new(1);
        lu.factor(&[4.0]).unwrap();
        let mut b = [2.0];
        lu.solve(&mut b);
        assert_eq!(b, [0.5]);
        let mut lu = Lu::<f64>::new(0);
        lu.factor(&[]).unwrap();
        lu.solve::<f64>(&mut []);
    }

    #[test]
    fn a_singular_matrix_is_an_error() {
        let mut lu = Lu::new(3);
        let a = [1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0];
        assert_eq!(lu.factor(&a), Err(Singular { column: 2 }));
        assert_eq!(lu.factor(&[0.0; 9]), Err(Singular { column: 0 }));
        let nan = [f64::NAN, 0.0, 0.0, 1.0];
        let mut lu2 = Lu::new(2);
        assert!(lu2.factor(&nan).is_err());
        assert!(Singular { column: 2 }.to_string().contains("column 2"));
    }

    #[test]
    fn dual_solutions_carry_the_derivative_of_the_inverse() {
        // d(A⁻¹b)/dε for A(ε) = A + ε·E₀₁: −A⁻¹ E₀₁ A⁻¹ b.
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, -1.0, 0.5, 2.0, 5.0];
        let b = [1.0, 2.0, 3.0];
        let mut lu = Lu::new(3);
        lu.factor(&a).unwrap();
        let mut x = b;
        lu.solve(&mut x);
        // E₀₁ x has x[1] in row 0.
        let mut dx = [-x[1], 0.0, 0.0];
        lu.solve(&mut dx);
        let mut ad: Vec<Dual64> = a.iter().map(|&v| Dual64::from(v)).collect();
        ad[1] = Dual64::new(a[1], 1.0);
        let mut lud = Lu::new(3);
        lud.factor(&ad).unwrap();
        let mut xd: Vec<Dual64> = b.iter().map(|&v| Dual64::from(v)).collect();
        lud.solve(&mut xd);
        for i in 0..3 {
            assert!((xd[i].re - x[i]).abs() < 1e-14);
            assert!(
                (xd[i].eps - dx[i]).abs() < 1e-14,
                "{} vs {}",
                xd[i].eps,
                dx[i]
            );
        }
        // An f64 factorisation solving a dual right-hand side: linear in the partials.
        let mut rhs: Vec<Dual64> = b.iter().map(|&v| Dual64::new(v, 2.0 * v)).collect();
        lu.solve(&mut rhs);
        for i in 0..3 {
            assert!((rhs[i].re - x[i]).abs() < 1e-14);
            assert!((rhs[i].eps - 2.0 * x[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn the_array_variant_agrees_with_the_heap_one() {
        // A zero in the top-left corner needs a row swap.
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 1.0], [4.0, -1.0, 3.0]];
        let x = [1.0, -2.0, 0.5];
        let flat = a.as_flattened();
        let rhs: [f64; 3] = matvec(flat, &x).try_into().unwrap();
        let small = LuArray::factor(a).unwrap();
        let mut b = rhs;
        small.solve(&mut b);
        let mut heap = Lu::new(3);
        heap.factor(flat).unwrap();
        let mut c = rhs;
        heap.solve(&mut c);
        assert_eq!(b, c);
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
        // Dual right-hand sides with an f64 factorisation.
        let mut d = rhs.map(|v| Dual64::new(v, 3.0 * v));
        small.solve(&mut d);
        for i in 0..3 {
            assert!((d[i].eps - 3.0 * x[i]).abs() < 1e-13);
        }
        assert_eq!(
            LuArray::factor([[1.0, 2.0], [2.0, 4.0]]).unwrap_err(),
            Singular { column: 1 }
        );
        assert!(LuArray::factor([[f64::NAN]]).is_err());
        LuArray::<f64, 0>::factor([]).unwrap().solve::<f64>(&mut []);
    }
}
