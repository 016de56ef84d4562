//! Dense linear algebra below every numerical layer: the LU factorisation
//! ([`lu`]) of the Rosenbrock methods and of the torn algebraic loops, and
//! the stage combinations `base + Σⱼ wⱼ·kⱼ` of the one-step methods and
//! their interpolants.

pub mod lu;

use crate::Scalar;

/// `out = base + Σⱼ w[j]·kⱼ` with `kⱼ = k[j·n..(j+1)·n]` and `n = out.len()`
/// (no `base`: the sum alone). One contiguous pass per block (vectorizes);
/// the increments are summed before `base` is added, so a stage argument
/// and its recomputation in a reverse sweep agree to the bit.
#[inline]
pub(crate) fn combine<T: Scalar>(out: &mut [T], base: Option<&[T]>, k: &[T], w: &[f64]) {
    let n = out.len();
    match w.first() {
        Some(&w0) => {
            for (o, &kv) in out.iter_mut().zip(&k[..n]) {
                *o = kv * w0;
            }
        }
        None => out.iter_mut().for_each(|o| *o = T::zero()),
    }
    for (j, &wj) in w.iter().enumerate().skip(1) {
        for (o, &kv) in out.iter_mut().zip(&k[j * n..(j + 1) * n]) {
            *o += kv * wj;
        }
    }
    if let Some(base) = base {
        for (o, &b) in out.iter_mut().zip(base) {
            *o = b + *o;
        }
    }
}

/// `acc += c·v`.
#[inline]
pub(crate) fn add(acc: &mut [f64], v: &[f64], c: f64) {
    for (a, &x) in acc.iter_mut().zip(v) {
        *a += c * x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combine_adds_the_weighted_blocks_to_the_base() {
        let k = [1.0, 2.0, 10.0, 20.0];
        let mut out = [0.0; 2];
        combine(&mut out, Some(&[0.5, -0.5]), &k, &[2.0, 0.1]);
        assert_eq!(out, [0.5 + 2.0 + 1.0, -0.5 + 4.0 + 2.0]);
        combine(&mut out, None, &k, &[]);
        assert_eq!(out, [0.0, 0.0]);
        let mut acc = [1.0, 1.0];
        add(&mut acc, &[2.0, 3.0], -0.5);
        assert_eq!(acc, [0.0, -0.5]);
    }
}
