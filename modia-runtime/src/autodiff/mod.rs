//! Forward-mode building blocks shared by slots, models, solvers and
//! sensitivities: dual-number seeding, vector–Jacobian products by chunks
//! of directions ([`forward_vjp`]), their second-order counterpart in
//! nested dual numbers ([`second_order_vjp`]) and the Jacobians of a
//! model's right-hand side ([`jacobian`]).
//!
//! This module sits below every layer that differentiates, so none of them
//! needs to import another for it.

pub mod jacobian;

use crate::Scalar;
use num_dual::{Derivative, Dual64, DualVec};

/// Directions per chunk of the forward-mode products.
pub(crate) const LANES: usize = 8;

/// The dual number of the forward-mode vector–Jacobian products.
pub(crate) type Lane = num_dual::DualSVec64<LANES>;

/// A dual number over `Dual64`: the inner part carries one directional
/// derivative, the outer [`LANES`] seeded ones, and the outer parts' inner
/// parts the second derivatives between the two (forward over forward).
pub(crate) type Nested = DualVec<Dual64, nalgebra::Const<LANES>>;

/// `0 + ε_lane` in `LANES` directions.
pub(crate) fn unit(lane: usize) -> Lane {
    let mut e = [0.0; LANES];
    e[lane] = 1.0;
    Lane::with_partials(0.0, &e)
}

/// What the inner derivative of [`second_order_vjp`] runs along.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Along<'d> {
    /// The states, along `d`.
    State(&'d [f64]),
    /// Time.
    Time,
}

/// `(x̄, p̄[wanted]) += ∇_(x, p) Σₘ wₘᵀ·(∂y/∂(x, t)·dₘ)` for `y = eval(t, x, p)`
/// and the pairs `(dₘ, wₘ)` of `pairs`: the gradient of weighted directional
/// derivatives (`J·d`, or `∂y/∂t`), exact, by nested dual numbers
/// ([`Nested`]), seeding the states and the entries `wanted` of `p` in
/// chunks of [`LANES`]. Returns the number of evaluations; an error of
/// `eval` is returned as it is.
#[allow(clippy::type_complexity)]
pub(crate) fn second_order_vjp<E>(
    t: f64,
    (x, p): (&[f64], &[f64]),
    pairs: &[(Along<'_>, &[f64])],
    wanted: &[usize],
    (x_bar, p_bar): (&mut [f64], &mut [f64]),
    eval: impl Fn(Nested, &[Nested], &[Nested], &mut [Nested]) -> Result<(), E>,
) -> Result<usize, E> {
    let n = x.len();
    let real = |v: f64| Nested::from_re(Dual64::from(v));
    let mut xs: Vec<Nested> = x.iter().map(|&v| real(v)).collect();
    let mut ps: Vec<Nested> = p.iter().map(|&v| real(v)).collect();
    let mut dx = vec![real(0.0); n];
    // The seeded variables, lane after lane: the states, then the wanted parameters.
    let vars: Vec<(bool, usize)> = (0..n)
        .map(|i| (true, i))
        .chain(wanted.iter().map(|&k| (false, k)))
        .collect();
    let mut evaluations = 0;
    for chunk in vars.chunks(LANES) {
        for (lane, &(state, i)) in chunk.iter().enumerate() {
            let mut e = nalgebra::SVector::<Dual64, LANES>::zeros();
            e[lane] = Dual64::from(1.0);
            let v = if state { &mut xs[i] } else { &mut ps[i] };
            v.eps = Derivative::some(e);
        }
        for &(along, w) in pairs {
            let tt = match along {
                Along::State(d) => {
                    for (xi, &di) in xs.iter_mut().zip(d) {
                        xi.re.eps = di;
                    }
                    real(t)
                }
                Along::Time => Nested::from_re(Dual64::new(t, 1.0)),
            };
            dx.iter_mut().for_each(|v| *v = real(0.0));
            evaluations += 1;
            let r = eval(tt, &xs, &ps, &mut dx);
            if let Along::State(_) = along {
                xs.iter_mut().for_each(|xi| xi.re.eps = 0.0);
            }
            r?;
            for (lane, &(state, i)) in chunk.iter().enumerate() {
                let d: f64 = dx
                    .iter()
                    .zip(w)
                    .map(|(v, &wi)| v.eps.0.as_ref().map_or(0.0, |e| e[lane].eps) * wi)
                    .sum();
                if state {
                    x_bar[i] += d;
                } else {
                    p_bar[i] += d;
                }
            }
        }
        for &(state, i) in chunk {
            let v = if state { &mut xs[i] } else { &mut ps[i] };
            v.eps = Derivative::none();
        }
    }
    Ok(evaluations)
}

/// `(ā, b̄) += (∂y/∂(a, b))ᵀ · y_bar` for `y = eval(a, b)` (its outputs
/// starting from zero), by forward mode in chunks of eight entries of `a`
/// and `b` together.
///
/// One evaluation per chunk: the default of [`crate::Slot::vjp`] (inputs
/// and weights) and of [`crate::Model::derivatives_vjp`] (states and
/// parameters). An error of `eval` is returned as it is.
pub(crate) fn forward_vjp<E>(
    (a, b): (&[f64], &[f64]),
    y_bar: &[f64],
    (a_bar, b_bar): (&mut [f64], &mut [f64]),
    eval: impl Fn(&[Lane], &[Lane], &mut [Lane]) -> Result<(), E>,
) -> Result<(), E> {
    let na = a.len();
    // The entries of `a`, then those of `b`: direction j is entry j.
    let mut ab: Vec<Lane> = a.iter().chain(b).map(|&v| Lane::constant(v)).collect();
    let mut y = vec![Lane::constant(0.0); y_bar.len()];
    for start in (0..ab.len()).step_by(LANES) {
        let end = ab.len().min(start + LANES);
        for (lane, v) in ab[start..end].iter_mut().enumerate() {
            *v = unit(lane) + v.re;
        }
        y.iter_mut().for_each(|v| *v = Lane::constant(0.0));
        eval(&ab[..na], &ab[na..], &mut y)?;
        for j in start..end {
            let d: f64 = y
                .iter()
                .zip(y_bar)
                .map(|(v, &w)| v.partial(j - start) * w)
                .sum();
            *(if j < na {
                &mut a_bar[j]
            } else {
                &mut b_bar[j - na]
            }) += d;
            ab[j] = Lane::constant(ab[j].re);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualNum;

    /// `y_i = a_i·b_i + sin(a_{i+1})` over 13 entries of `a` and `b` (more than
    /// one chunk in each, a chunk straddling the two), against the analytic
    /// transpose, added to what the adjoints held.
    #[test]
    fn forward_vjp_is_the_transposed_jacobian_across_chunks() {
        let n = 13;
        let a: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 1.0).collect();
        let b: Vec<f64> = (0..n).map(|i| 1.0 / (i as f64 + 2.0)).collect();
        let y_bar: Vec<f64> = (0..n - 1).map(|i| (i as f64).cos()).collect();
        let (mut a_bar, mut b_bar) = (vec![0.5; n], vec![-0.25; n]);
        let eval = |a: &[Lane], b: &[Lane], y: &mut [Lane]| {
            for (i, y) in y.iter_mut().enumerate() {
                *y = a[i] * b[i] + a[i + 1].sin();
            }
            Ok::<(), ()>(())
        };
        forward_vjp((&a, &b), &y_bar, (&mut a_bar, &mut b_bar), eval).unwrap();
        for j in 0..n {
            let mut da = 0.5;
            let mut db = -0.25;
            if j < n - 1 {
                da += y_bar[j] * b[j];
                db += y_bar[j] * a[j];
            }
            if j > 0 {
                da += y_bar[j - 1] * a[j].cos();
            }
            assert!((a_bar[j] - da).abs() < 1e-14, "a_bar[{j}]");
            assert!((b_bar[j] - db).abs() < 1e-14, "b_bar[{j}]");
        }
    }

    /// `y₀ = a₀·a₁²·sin(t) + b₀·a₂`, `y₁ = exp(a₀)·b₁·t²` over 3 states and
    /// 2 parameters (more than one chunk of lanes with both parameters
    /// wanted): the gradients of `wᵀ·J·d` and of `wᵀ·∂y/∂t` against
    /// their analytic expressions.
    #[test]
    fn second_order_products_match_the_analytic_hessians() {
        let (t, a, b) = (0.7f64, [0.3, -1.2, 0.8], [1.5, -0.4]);
        let (d, w) = ([0.2, -0.5, 1.1], [0.9, -1.3]);
        let eval = |t: Nested, a: &[Nested], b: &[Nested], y: &mut [Nested]| {
            y[0] = a[0] * a[1] * a[1] * t.sin() + b[0] * a[2];
            y[1] = a[0].exp() * b[1] * t * t;
            Ok::<(), ()>(())
        };
        // Many states, to cross a chunk: pad the states with unused ones.
        let mut x = a.to_vec();
        x.extend([0.0; 7]);
        let mut dd = d.to_vec();
        dd.extend([0.0; 7]);
        let (mut x_bar, mut p_bar) = (vec![0.0; 10], vec![0.0; 2]);
        let evals = second_order_vjp(
            t,
            (&x, &b),
            &[(Along::State(&dd), &w), (Along::Time, &w)],
            &[1, 0],
            (&mut x_bar, &mut p_bar),
            eval,
        )
        .unwrap();
        assert_eq!(evals, 4, "2 pairs × 2 chunks of lanes");
        let (s, c) = (t.sin(), t.cos());
        let e = a[0].exp();
        // G = w₀ (J₀·d) + w₁ (J₁·d) + w₀ ∂y₀/∂t + w₁ ∂y₁/∂t, with
        // J₀·d = a₁² s d₀ + 2 a₀ a₁ s d₁ + b₀ d₂, J₁·d = e b₁ t² d₀,
        // ∂y₀/∂t = a₀ a₁² c, ∂y₁/∂t = 2 e b₁ t.
        let ga0 = w[0] * (2.0 * a[1] * s * d[1])
            + w[1] * e * b[1] * t * t * d[0]
            + w[0] * a[1] * a[1] * c
            + w[1] * 2.0 * e * b[1] * t;
        let ga1 =
            w[0] * (2.0 * a[1] * s * d[0] + 2.0 * a[0] * s * d[1]) + w[0] * 2.0 * a[0] * a[1] * c;
        let gb0 = w[0] * d[2];
        let gb1 = w[1] * e * t * t * d[0] + w[1] * 2.0 * e * t;
        for (got, want) in [
            (x_bar[0], ga0),
            (x_bar[1], ga1),
            (x_bar[2], 0.0),
            (p_bar[0], gb0),
            (p_bar[1], gb1),
        ] {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
        assert!(x_bar[3..].iter().all(|&v| v == 0.0));
    }

    /// An error of the evaluation is returned, not swallowed.
    #[test]
    fn an_error_of_the_evaluation_is_returned() {
        let eval = |_: &[Lane], _: &[Lane], _: &mut [Lane]| Err("refused");
        let r = forward_vjp((&[1.0], &[]), &[1.0], (&mut [0.0], &mut []), eval);
        assert_eq!(r, Err("refused"));
    }
}
