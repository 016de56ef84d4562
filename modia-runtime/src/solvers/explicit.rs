//! One explicit Runge–Kutta step over a Butcher tableau, forward and in
//! reverse: Tsit5 ([`super::tsit5`]) and RK4 ([`super::rk4`]) are data.
//!
//! A [`Tableau`] is FSAL: its last row of `A` is `b`, so its last stage is
//! `f` at the new point, which the interpolant reads and the next step
//! reuses as its first stage. The dense output is the continuous extension
//! `y0 + h·Σᵢ bᵢ(θ)·kᵢ` over all stages (for RK4, the cubic Hermite
//! interpolant written over its stages).
//!
//! # The reverse step
//!
//! Given `ȳ₁` (the adjoint of the new point) and the adjoints of the save
//! points inside the step, [`ExplicitReverse`] runs back through the stages:
//! a save at `θ` feeds `ȳ₀` and `k̄ᵢ += h·bᵢ(θ)·s̄`; `y₁ = y₀ + h·Σ bⱼkⱼ` feeds
//! `ȳ₀` and `k̄ⱼ += h·bⱼ·ȳ₁`; each stage `kᵢ = f(tᵢ, Yᵢ)`, last first,
//! pulls `k̄ᵢ` back through `f` ([`Pullback::vjp`]) into `Ȳᵢ`, which feeds
//! `ȳ₀` and `k̄ⱼ += h·aᵢⱼ·Ȳᵢ` for `j < i`. The stage arguments are
//! recomputed from the taped `y₀` and stages with the forward step's own
//! arithmetic, so they are the forward's to the bit.

use super::method::{Method, StepTimes};
use super::reverse::{Pullback, ReverseStep};
use super::rhs::{Failure, Rhs};
use crate::dense::{DenseKind, MAX_STAGES, interpolate_stages, stage_weights};
use crate::linalg::{add, combine};
use crate::{Model, Scalar, SimError, Slots};
use std::marker::PhantomData;

/// The coefficients of an explicit, FSAL Runge–Kutta method with its
/// continuous extension.
#[derive(Debug)]
pub(crate) struct Tableau {
    /// Nodes `cᵢ` (stage `i` is evaluated at `t + cᵢ·h`; `c = 1` at the
    /// step's end time, just below a stop it lands on).
    pub c: &'static [f64],
    /// The strictly lower triangle of the Runge–Kutta matrix: row `i` has
    /// `i` entries, the last row is `b` without its last (zero) entry.
    pub a: &'static [&'static [f64]],
    /// Weights `bᵢ − b̂ᵢ` of the error estimate (new point minus embedded
    /// solution), or `None` for a method without one (fixed step only).
    pub e: Option<&'static [f64]>,
    /// Dense-output polynomials: `bᵢ(θ) = Σₘ dense[i][m]·θ^(m+1)`.
    pub dense: &'static [[f64; 4]],
    /// Order of the embedded solution (local error `O(h^(order+1))`).
    pub embedded_order: u32,
    /// `h·|λ|` on the negative real axis beyond which an accepted step
    /// counts as limited by stability (see [`Method::stability_limited`]).
    pub stiffness_bound: Option<f64>,
}

impl Tableau {
    /// Number of stages (the FSAL stage included).
    pub const fn stages(&self) -> usize {
        self.c.len()
    }

    /// The time of stage `i` of a step from `t` of size `h` ending at `t_end`.
    #[inline]
    fn stage_time(&self, i: usize, t: f64, h: f64, t_end: f64) -> f64 {
        if self.c[i] == 1.0 {
            t_end
        } else {
            t + self.c[i] * h
        }
    }

    /// `h·aᵢⱼ` for `j < i`, on the stack.
    #[inline]
    fn scaled_row(&self, i: usize, h: f64) -> ([f64; MAX_STAGES], usize) {
        let mut w = [0.0; MAX_STAGES];
        for (w, &a) in w.iter_mut().zip(self.a[i]) {
            *w = a * h;
        }
        (w, self.a[i].len())
    }
}

/// A type naming one [`Tableau`], so that a method over it has a type.
pub(crate) trait HasTableau {
    /// The method's coefficients.
    const TABLEAU: &'static Tableau;
}

/// An explicit Runge–Kutta method over the tableau of `B`, with its stage
/// buffers for one solve.
#[derive(Debug, Clone)]
pub(crate) struct Explicit<T, B> {
    n: usize,
    /// Stage derivatives, stage `s` at `k[s·n..(s+1)·n]`.
    k: Vec<T>,
    /// Stage argument.
    ytmp: Vec<T>,
    tableau: PhantomData<B>,
}

impl<T: Scalar, B: HasTableau> Method<T> for Explicit<T, B> {
    const DENSE: DenseKind = DenseKind::Stages(B::TABLEAU.dense);
    const EMBEDDED_ORDER: u32 = B::TABLEAU.embedded_order;
    type Reverse = ExplicitReverse<B>;

    fn with_states(n: usize) -> Self {
        Explicit {
            n,
            k: vec![T::zero(); B::TABLEAU.stages() * n],
            ytmp: vec![T::zero(); n],
            tableau: PhantomData,
        }
    }

    fn first_derivative_mut(&mut self) -> &mut [T] {
        &mut self.k[..self.n]
    }

    fn step<M: Model, S: Slots>(
        &mut self,
        rhs: &mut Rhs<'_, M, S, T>,
        t: f64,
        h: f64,
        t_end: f64,
        y: &[T],
        y_new: &mut [T],
        err: Option<&mut [T]>,
    ) -> Result<(), Failure> {
        let tab = B::TABLEAU;
        let (n, stages) = (self.n, tab.stages());
        for s in 1..stages {
            let (done, rest) = self.k.split_at_mut(s * n);
            let (ha, len) = tab.scaled_row(s, h);
            let arg: &mut [T] = if s == stages - 1 {
                &mut *y_new
            } else {
                &mut self.ytmp
            };
            combine(arg, Some(y), done, &ha[..len]);
            rhs.eval(tab.stage_time(s, t, h, t_end), arg, &mut rest[..n])?;
        }
        if let (Some(err), Some(e)) = (err, tab.e) {
            let mut he = [0.0; MAX_STAGES];
            for (w, &e) in he.iter_mut().zip(e) {
                *w = e * h;
            }
            combine(err, None, &self.k, &he[..e.len()]);
        }
        Ok(())
    }

    /// `h·‖kₛ − kₛ₋₁‖ / ‖Yₛ − Yₛ₋₁‖` of the last two stages (both at `t + h`)
    /// beyond the tableau's stiffness bound, on the real parts.
    fn stability_limited(&self, h: f64, y_new: &[T]) -> bool {
        let Some(bound) = B::TABLEAU.stiffness_bound else {
            return false;
        };
        let n = self.n;
        let s = B::TABLEAU.stages();
        let (k_prev, k_last) = self.k[(s - 2) * n..].split_at(n);
        let squares = |a: &[T], b: &[T]| -> f64 {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x.value() - y.value()).powi(2))
                .sum()
        };
        let (dk, dy) = (squares(k_last, k_prev), squares(y_new, &self.ytmp));
        dy > 0.0 && h * h * dk > bound * bound * dy
    }

    fn reuse_last(&mut self) {
        let n = self.n;
        self.k.copy_within((B::TABLEAU.stages() - 1) * n.., 0);
    }

    fn interpolate(&self, theta: f64, h: f64, y0: &[T], _y1: &[T], out: &mut [T]) {
        interpolate_stages(B::TABLEAU.dense, theta, h, y0, &self.k, out);
    }

    fn push_segment(&self, y0: &[T], _y1: &[T], data: &mut Vec<T>) {
        data.extend_from_slice(y0);
        data.extend_from_slice(&self.k);
    }

    fn tape_len(n: usize) -> usize {
        (1 + B::TABLEAU.stages()) * n
    }

    fn record(&self, y0: &[T], tape: &mut Vec<f64>) {
        tape.extend(y0.iter().chain(&self.k).map(Scalar::value));
    }
}

/// The reverse step of [`Explicit`] (see the [module docs](self)).
#[derive(Debug, Clone)]
pub(crate) struct ExplicitReverse<B> {
    /// Stage adjoints `k̄`, stage after stage.
    k_bar: Vec<f64>,
    /// Adjoint of the step start.
    y0_bar: Vec<f64>,
    /// A stage argument and the adjoint pulled back through it.
    arg: Vec<f64>,
    stage_bar: Vec<f64>,
    tableau: PhantomData<B>,
}

impl<B: HasTableau> ReverseStep for ExplicitReverse<B> {
    fn with_states(n: usize) -> Self {
        ExplicitReverse {
            k_bar: vec![0.0; B::TABLEAU.stages() * n],
            y0_bar: vec![0.0; n],
            arg: vec![0.0; n],
            stage_bar: vec![0.0; n],
            tableau: PhantomData,
        }
    }

    fn vjp_step<M: Model, S: Slots>(
        &mut self,
        pb: &mut Pullback<'_, M, S>,
        st: &StepTimes,
        tape: &[f64],
        saves: &[(f64, &[f64])],
        y_bar: &mut [f64],
    ) -> Result<(), SimError> {
        let tab = B::TABLEAU;
        let (n, stages) = (y_bar.len(), tab.stages());
        let last = stages - 1;
        let h = st.h;
        let (y0, k) = tape.split_at(n);
        let Self {
            k_bar,
            y0_bar,
            arg,
            stage_bar,
            ..
        } = self;
        k_bar.fill(0.0);
        y0_bar.fill(0.0);
        let mut w = [0.0; MAX_STAGES];
        for &(theta, s_bar) in saves {
            add(y0_bar, s_bar, 1.0);
            stage_weights(tab.dense, theta, &mut w[..stages]);
            for (i, &b) in w[..stages].iter().enumerate() {
                add(&mut k_bar[i * n..(i + 1) * n], s_bar, h * b);
            }
        }
        let zero = |v: &[f64]| v.iter().all(|&x| x == 0.0);
        if zero(y_bar) && zero(k_bar) {
            y_bar.copy_from_slice(y0_bar);
            return Ok(());
        }
        // The FSAL stage f(t_end, y₁), read by the interpolant only.
        if !zero(&k_bar[last * n..]) {
            let (ha, len) = tab.scaled_row(last, h);
            combine(arg, Some(y0), k, &ha[..len]);
            pb.vjp(st.t_end, arg, &k_bar[last * n..], stage_bar)?;
            add(y_bar, stage_bar, 1.0);
        }
        // Stage s reads Yₛ = y₀ + h Σ_{j<s} aₛⱼ kⱼ; the last "stage
        // argument" is y₁ itself.
        for s in (1..stages).rev() {
            if s == last {
                stage_bar.copy_from_slice(y_bar);
            } else {
                let ks_bar = &k_bar[s * n..(s + 1) * n];
                if zero(ks_bar) {
                    continue;
                }
                let (ha, len) = tab.scaled_row(s, h);
                combine(arg, Some(y0), k, &ha[..len]);
                let ts = tab.stage_time(s, st.t, h, st.t_end);
                pb.vjp(ts, arg, ks_bar, stage_bar)?;
            }
            add(y0_bar, stage_bar, 1.0);
            for (j, &a) in tab.a[s].iter().enumerate() {
                add(&mut k_bar[j * n..(j + 1) * n], stage_bar, h * a);
            }
        }
        pb.vjp(st.t_first, y0, &k_bar[..n], stage_bar)?;
        add(y0_bar, stage_bar, 1.0);
        y_bar.copy_from_slice(y0_bar);
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }
    fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x * y).collect()
    }

    /// The weights `b` of a tableau (its last row of `A`, then 0).
    pub(crate) fn weights(t: &Tableau) -> Vec<f64> {
        let mut b = t.a[t.stages() - 1].to_vec();
        b.push(0.0);
        b
    }

    fn amul(t: &Tableau, v: &[f64]) -> Vec<f64> {
        (0..t.stages())
            .map(|i| t.a[i].iter().zip(v).map(|(a, x)| a * x).sum())
            .collect()
    }

    /// `b·Φ(τ) − θ^ρ(τ)/γ(τ)` for the 17 rooted trees `τ` of order
    /// `ρ(τ) ≤ 5`, with their orders: the order conditions of the weights
    /// `b` (θ = 1) or of the dense weights `b(θ)`.
    pub(crate) fn order_defects(t: &Tableau, b: &[f64], theta: f64) -> Vec<(usize, f64)> {
        let c = t.c.to_vec();
        let one = vec![1.0; t.stages()];
        let c2 = mul(&c, &c);
        let c3 = mul(&c2, &c);
        let ac = amul(t, &c);
        let ac2 = amul(t, &c2);
        let aac = amul(t, &ac);
        vec![
            (1, dot(b, &one) - theta),
            (2, dot(b, &c) - theta.powi(2) / 2.0),
            (3, dot(b, &c2) - theta.powi(3) / 3.0),
            (3, dot(b, &ac) - theta.powi(3) / 6.0),
            (4, dot(b, &c3) - theta.powi(4) / 4.0),
            (4, dot(b, &mul(&c, &ac)) - theta.powi(4) / 8.0),
            (4, dot(b, &ac2) - theta.powi(4) / 12.0),
            (4, dot(b, &aac) - theta.powi(4) / 24.0),
            (5, dot(b, &mul(&c3, &c)) - theta.powi(5) / 5.0),
            (5, dot(b, &mul(&c2, &ac)) - theta.powi(5) / 10.0),
            (5, dot(b, &mul(&c, &ac2)) - theta.powi(5) / 15.0),
            (5, dot(b, &mul(&c, &aac)) - theta.powi(5) / 30.0),
            (5, dot(b, &mul(&ac, &ac)) - theta.powi(5) / 20.0),
            (5, dot(b, &amul(t, &c3)) - theta.powi(5) / 20.0),
            (5, dot(b, &amul(t, &mul(&c, &ac))) - theta.powi(5) / 40.0),
            (5, dot(b, &amul(t, &ac2)) - theta.powi(5) / 60.0),
            (5, dot(b, &amul(t, &aac)) - theta.powi(5) / 120.0),
        ]
    }

    /// The structure every tableau must have: rows of `A` summing to `c`,
    /// FSAL (last node 1), weights summing to 1, error weights summing to
    /// 0, dense weights equal to `b` at θ = 1 and 0 at θ = 0, and at most
    /// [`MAX_STAGES`] stages.
    pub(crate) fn check_structure(t: &Tableau) {
        let s = t.stages();
        assert!(s <= MAX_STAGES && t.a.len() == s && t.dense.len() == s);
        for i in 0..s {
            assert_eq!(t.a[i].len(), i, "row {i} of A");
            let sum: f64 = t.a[i].iter().sum();
            assert!((sum - t.c[i]).abs() < 1e-14, "row {i}: {sum} vs {}", t.c[i]);
        }
        assert_eq!(t.c[s - 1], 1.0, "FSAL: the last stage is at the new point");
        let b = weights(t);
        assert!((b.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        if let Some(e) = t.e {
            assert_eq!(e.len(), s);
            assert!(e.iter().sum::<f64>().abs() < 1e-15, "b̂ sums to 1 too");
        }
        let mut w = vec![0.0; s];
        stage_weights(t.dense, 1.0, &mut w);
        for i in 0..s {
            assert!(
                (w[i] - b[i]).abs() < 1e-14,
                "b_{i}(1) = {} vs {}",
                w[i],
                b[i]
            );
        }
        stage_weights(t.dense, 0.0, &mut w);
        assert!(w.iter().all(|&x| x == 0.0));
    }
}
