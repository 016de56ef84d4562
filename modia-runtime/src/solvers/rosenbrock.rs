//! Rodas4: the L-stable, stiffly accurate Rosenbrock method of order 4 with
//! an embedded method of order 3 (E. Hairer, G. Wanner, "Solving Ordinary
//! Differential Equations II", 2nd ed., Springer 1996, Sec. IV.7; Hairer's
//! `rodas.f`), with its 3rd-order dense output.
//!
//! # The scheme
//!
//! In the transformed form of `rodas.f` (coefficients `a`, `C`, `c`, `d` and
//! the dense-output coefficients `h` as in Hairer's code and, identically,
//! in OrdinaryDiffEq.jl's `Rodas4Tableau`), with `W = I/(hγ) − J`,
//! `J = ∂f/∂x(t, y)`, `f_t = ∂f/∂t(t, y)` and `γ = 1/4`:
//!
//! ```text
//! uᵢ = y + Σ_{j<i} aᵢⱼ kⱼ,      W kᵢ = f(t + cᵢh, uᵢ) + Σ_{j<i} (Cᵢⱼ/h) kⱼ + h dᵢ f_t
//! y_new = u₆ + k₆,               error estimate k₆ (ŷ = u₆)
//! ```
//!
//! Stages 5 and 6 are at `c = 1` (`u₆ = u₅ + k₅`): the method is stiffly
//! accurate, the new value is the last stage. The dense output is
//! `y(t + θh) = (1−θ)·y + θ·(y_new + (1−θ)·(κ₁ + θ·κ₂))` with
//! `κ₁ = Σ h₂ⱼkⱼ`, `κ₂ = Σ h₃ⱼkⱼ`; as a cubic through `y` and `y_new` it is
//! stored as a cubic Hermite segment (exact, up to rounding), so the stored
//! dense output uses [`DenseKind::Hermite`].
//!
//! # Jacobian, linear algebra and dual numbers
//!
//! At every new step start ([`Method::prepare`]) the Jacobian and `f_t`
//! are computed on the real parts in `f64`, by dual numbers
//! ([`JacobianWorkspace`]: `DualSVec64<8>` seeded on the states, `Dual64`
//! on time). `W` is LU-factorised in `f64` once per attempted step (again
//! after a rejection, as `h` changed; the Jacobian is kept).
//!
//! For a scalar type with derivative parts (forward sensitivities), the
//! stage right-hand sides are computed in that type and solved with the
//! same `f64` factorisation: exact for the values, which take the same
//! steps as an `f64` solve would with [`crate::ErrorNorm::ValuesOnly`].
//! Differentiating the steps with `J` and `f_t` held fixed would give a
//! W-method-like scheme for the derivative parts (Rodas4 applied to the
//! sensitivity system with its Jacobian's lower-left block `J' = ∂J/∂x·s +
//! ∂J/∂p` left out). That is consistent but not of order 4, and on stiff
//! problems its error estimate for the partials is poor: on Robertson with
//! [`crate::ErrorNorm::WithPartials`] the step size collapsed (100 000
//! steps before t = 0.12). So the missing terms are added: each stage gets
//! `W⁻¹·(J'·kᵢ)`, with `J'·kᵢ` the central difference in `δ` of the dual
//! evaluations `f(t, y ± δ·kᵢ)` (exact derivative parts; the difference is
//! exact for models quadratic in the states, `O(δ²)` ≈ 1e-10 relative
//! otherwise), and `f_t` gets its derivative parts by a forward
//! second-order difference in time. The derivative parts are then Rodas4
//! applied to the forward sensitivity system, up to those differences; the
//! tests compare them with finite differences of `f64` solves (Robertson:
//! agreement to ~1e-9 relative). Cost: 14 extra evaluations of `f` (in
//! the dual type) per step, none in `f64`.

use super::method::{Method, StepTimes};
use super::reverse::{Along, Pullback, ReverseStep};
use super::rhs::{Failure, Rhs};
use crate::autodiff::jacobian::JacobianWorkspace;
use crate::dense::DenseKind;
use crate::linalg::add;
use crate::linalg::lu::{Lu, solve_transposed};
use crate::{Model, ModelError, Scalar, SimError, Slots};

/// Number of stages.
pub(crate) const STAGES: usize = 6;

/// `γ`, the diagonal of the Rosenbrock matrix.
pub(crate) const GAMMA: f64 = 0.25;

/// Nodes `cᵢ`.
pub(crate) const C: [f64; STAGES] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];

/// `dᵢ = Σⱼ γᵢⱼ` (`γᵢᵢ = γ` included), the weights of `h·f_t`.
pub(crate) const D: [f64; STAGES] = [0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0];

/// Transformed stage coefficients `aᵢⱼ`, `j < i` (row 5 is row 4 plus `k₅`).
pub(crate) const A: [[f64; STAGES - 1]; STAGES] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0],
    [
        3.314825187068521,
        2.896124015972201,
        0.9986419139977817,
        0.0,
        0.0,
    ],
    [
        1.221224509226641,
        6.019134481288629,
        12.53708332932087,
        -0.687886036105895,
        0.0,
    ],
    [
        1.221224509226641,
        6.019134481288629,
        12.53708332932087,
        -0.687886036105895,
        1.0,
    ],
];

/// Transformed coupling coefficients `Cᵢⱼ`, `j < i` (divided by `h` in use).
pub(crate) const CC: [[f64; STAGES - 1]; STAGES] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0],
    [
        -0.1073529058151375,
        -9.594562251023355,
        -20.47028614809616,
        0.0,
        0.0,
    ],
    [
        7.496443313967647,
        -10.24680431464352,
        -33.99990352819905,
        11.7089089320616,
        0.0,
    ],
    [
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    ],
];

/// Dense-output coefficients: `κ₁ = Σⱼ H[0][j]·kⱼ`, `κ₂ = Σⱼ H[1][j]·kⱼ`.
pub(crate) const H: [[f64; STAGES - 1]; 2] = [
    [
        10.12623508344586,
        -7.487995877610167,
        -34.80091861555747,
        -7.992771707568823,
        1.025137723295662,
    ],
    [
        -0.6762803392801253,
        6.087714651680015,
        16.43084320892478,
        24.76722511418386,
        -6.594389125716872,
    ],
];

/// Rodas4 with its buffers for one solve.
#[derive(Debug, Clone)]
pub(crate) struct Rodas4<T> {
    n: usize,
    /// `f(t, y)` at the step start.
    f0: Vec<T>,
    /// Stage increments, stage `s` at `k[s·n..(s+1)·n]`.
    k: Vec<T>,
    /// Stage argument.
    u: Vec<T>,
    /// Dense-output vectors `κ₁, κ₂` of the last step.
    kd: Vec<T>,
    /// `J`, row-major, at the step start.
    jac: Vec<f64>,
    /// `∂f/∂t` at the step start.
    dfdt: Vec<f64>,
    /// With derivative parts: `∂f/∂t` in `T` (partials by differences).
    dfdt_t: Vec<T>,
    /// Scratch for the second-derivative terms.
    gp: Vec<T>,
    gm: Vec<T>,
    ud: Vec<T>,
    /// Time of the Jacobian.
    t_jac: f64,
    /// Real parts of the state and parameters at the step start.
    xv: Vec<f64>,
    pv: Vec<f64>,
    ws: JacobianWorkspace,
    lu: Lu<f64>,
    /// The step size `W` was last factorised for (NaN: none for this `J`).
    h_lu: f64,
    /// The size of the last step (for the stored dense output).
    h_last: f64,
    /// `f0` is not `f` at the step start yet (after [`Method::reuse_last`]).
    stale: bool,
    jacobians: usize,
    factorizations: usize,
}

/// `u = y + Σ_{j<s} aₛⱼ kⱼ` (the stages one after another in `k`), the
/// argument of stage `s`; the reverse step recomputes it with the same
/// arithmetic.
fn stage_argument<T: Scalar>(s: usize, y: &[T], k: &[T], u: &mut [T]) {
    let n = y.len();
    u.copy_from_slice(y);
    for (j, &a) in A[s][..s].iter().enumerate() {
        if a != 0.0 {
            for (u, &kj) in u.iter_mut().zip(&k[j * n..(j + 1) * n]) {
                *u += kj * a;
            }
        }
    }
}

impl<T: Scalar> Rodas4<T> {
    /// With derivative parts: adds `W⁻¹·(J'·kₛ)` to the stage `kₛ`, where
    /// `J'` is the derivative of the Jacobian along the seeds (the
    /// lower-left block of the Jacobian of the sensitivity system), so that
    /// the derivative parts follow Rodas4 applied to the forward
    /// sensitivity system. `J'·v` is the derivative in `δ` of the dual
    /// evaluation `f(t, y + δ·v)` (exact derivative parts), taken by a
    /// central difference (exact for models quadratic in the states).
    fn second_order_term<M: Model, S: Slots>(
        &mut self,
        rhs: &mut Rhs<'_, M, S, T>,
        y: &[T],
        s: usize,
    ) -> Result<(), Failure> {
        if T::PARTIALS == 0 {
            return Ok(());
        }
        let n = self.n;
        let ks = &self.k[s * n..(s + 1) * n];
        let kmax = ks.iter().fold(0.0f64, |m, k| m.max(k.value().abs()));
        if kmax == 0.0 || !kmax.is_finite() {
            return Ok(());
        }
        let ymax = y.iter().fold(0.0f64, |m, v| m.max(v.value().abs()));
        let delta = f64::EPSILON.cbrt() * ymax.max(1e-3 * kmax).max(f64::MIN_POSITIVE) / kmax;
        for i in 0..n {
            self.ud[i] = y[i] + ks[i].value() * delta;
        }
        rhs.eval(self.t_jac, &self.ud, &mut self.gp)?;
        let ks = &self.k[s * n..(s + 1) * n];
        for i in 0..n {
            self.ud[i] = y[i] - ks[i].value() * delta;
        }
        rhs.eval(self.t_jac, &self.ud, &mut self.gm)?;
        for i in 0..n {
            let d = (self.gp[i] - self.gm[i]) / (2.0 * delta);
            self.gp[i] = d - T::from(d.value());
        }
        self.lu.solve(&mut self.gp);
        for (k, &c) in self.k[s * n..(s + 1) * n].iter_mut().zip(&self.gp) {
            *k += c;
        }
        Ok(())
    }

    /// Builds `W = I/(hγ) − J` and factorises it, unless already done for `h`.
    fn factor(&mut self, t: f64, h: f64) -> Result<(), Failure> {
        if h == self.h_lu {
            return Ok(());
        }
        let n = self.n;
        let inv = 1.0 / (h * GAMMA);
        let w = self.lu.matrix_mut();
        for (wij, &jij) in w.iter_mut().zip(&self.jac) {
            *wij = -jij;
        }
        for i in 0..n {
            w[i * n + i] += inv;
        }
        self.factorizations += 1;
        self.h_lu = f64::NAN;
        self.lu.factor_in_place().map_err(|e| Failure::Model {
            t,
            source: ModelError::Evaluation {
                message: format!("Rodas4: the iteration matrix I/(hγ) − J with h = {h:e}: {e}"),
            },
        })?;
        self.h_lu = h;
        Ok(())
    }
}

impl<T: Scalar> Method<T> for Rodas4<T> {
    const DENSE: DenseKind = DenseKind::Hermite;
    const EMBEDDED_ORDER: u32 = 3;
    type Reverse = Rodas4Reverse;

    fn with_states(n: usize) -> Self {
        Rodas4 {
            n,
            f0: vec![T::zero(); n],
            k: vec![T::zero(); STAGES * n],
            u: vec![T::zero(); n],
            kd: vec![T::zero(); 2 * n],
            jac: vec![0.0; n * n],
            dfdt: vec![0.0; n],
            dfdt_t: vec![T::zero(); if T::PARTIALS > 0 { n } else { 0 }],
            gp: vec![T::zero(); if T::PARTIALS > 0 { n } else { 0 }],
            gm: vec![T::zero(); if T::PARTIALS > 0 { n } else { 0 }],
            ud: vec![T::zero(); if T::PARTIALS > 0 { n } else { 0 }],
            t_jac: f64::NAN,
            xv: vec![0.0; n],
            pv: Vec::new(),
            ws: JacobianWorkspace::new(),
            lu: Lu::new(n),
            h_lu: f64::NAN,
            h_last: 0.0,
            stale: false,
            jacobians: 0,
            factorizations: 0,
        }
    }

    fn first_derivative_mut(&mut self) -> &mut [T] {
        self.stale = false;
        &mut self.f0
    }

    fn prepare<M: Model, S: Slots>(
        &mut self,
        model: &M,
        slots: &S,
        rhs: &mut Rhs<'_, M, S, T>,
        t: f64,
        y: &[T],
    ) -> Result<(), Failure> {
        if self.stale {
            rhs.eval(t, y, &mut self.f0)?;
            self.stale = false;
        }
        for (v, yi) in self.xv.iter_mut().zip(y) {
            *v = yi.value();
        }
        self.pv.clear();
        self.pv.extend(rhs.parameters().iter().map(|p| p.value()));
        self.jacobians += 1;
        self.h_lu = f64::NAN;
        let fail = |source| Failure::Model { t, source };
        self.ws
            .state_jacobian(model, slots, t, &self.xv, &self.pv, &mut self.jac)
            .map_err(fail)?;
        self.ws
            .time_derivative(model, slots, t, &self.xv, &self.pv, &mut self.dfdt, None)
            .map_err(fail)?;
        self.t_jac = t;
        if T::PARTIALS > 0 {
            // The derivative parts of ∂f/∂t, by a one-sided second-order
            // difference (forward, so that a stop just behind `t` is not
            // crossed). If the model refuses a time past `t` (past the end
            // of the span, say), they are left out.
            let tau = f64::EPSILON.cbrt() * t.abs().max(1.0);
            let ok = rhs.eval(t + tau, y, &mut self.gp).is_ok()
                && rhs.eval(t + 2.0 * tau, y, &mut self.gm).is_ok();
            for i in 0..self.n {
                self.dfdt_t[i] = if ok {
                    let d = (self.gp[i] * 4.0 - self.f0[i] * 3.0 - self.gm[i]) / (2.0 * tau);
                    d - T::from(d.value()) + self.dfdt[i]
                } else {
                    T::from(self.dfdt[i])
                };
            }
        }
        Ok(())
    }

    fn linear_algebra_stats(&self) -> (usize, usize) {
        (self.jacobians, self.factorizations)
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
        let n = self.n;
        self.factor(t, h)?;
        self.h_last = h;
        // Stage 1: W k₁ = f(t, y) + h d₁ f_t.
        let hd = h * D[0];
        if T::PARTIALS > 0 {
            for i in 0..n {
                self.k[i] = self.f0[i] + self.dfdt_t[i] * hd;
            }
        } else {
            for i in 0..n {
                self.k[i] = self.f0[i] + hd * self.dfdt[i];
            }
        }
        self.lu.solve(&mut self.k[..n]);
        self.second_order_term(rhs, y, 0)?;
        for s in 1..STAGES {
            let (done, rest) = self.k.split_at_mut(s * n);
            let ks = &mut rest[..n];
            stage_argument(s, y, done, &mut self.u);
            let ts = if C[s] == 1.0 { t_end } else { t + C[s] * h };
            rhs.eval(ts, &self.u, ks)?;
            // + Σ (Cₛⱼ/h) kⱼ + h dₛ f_t.
            for (j, &c) in CC[s][..s].iter().enumerate() {
                let ch = c / h;
                for (kv, &kj) in ks.iter_mut().zip(&done[j * n..(j + 1) * n]) {
                    *kv += kj * ch;
                }
            }
            if D[s] != 0.0 {
                let hd = h * D[s];
                if T::PARTIALS > 0 {
                    for (kv, &ft) in ks.iter_mut().zip(&self.dfdt_t) {
                        *kv += ft * hd;
                    }
                } else {
                    for (kv, &ft) in ks.iter_mut().zip(&self.dfdt) {
                        *kv += hd * ft;
                    }
                }
            }
            self.lu.solve(ks);
            self.second_order_term(rhs, y, s)?;
        }
        // y_new = u₆ + k₆ (u holds u₆), error k₆.
        let k6 = &self.k[(STAGES - 1) * n..];
        for i in 0..n {
            y_new[i] = self.u[i] + k6[i];
        }
        if let Some(err) = err {
            err.copy_from_slice(k6);
        }
        let (kd1, kd2) = self.kd.split_at_mut(n);
        kd1.fill(T::zero());
        kd2.fill(T::zero());
        for (j, (&h0, &h1)) in H[0].iter().zip(&H[1]).enumerate() {
            let kj = &self.k[j * n..(j + 1) * n];
            for i in 0..n {
                kd1[i] += kj[i] * h0;
                kd2[i] += kj[i] * h1;
            }
        }
        Ok(())
    }

    fn reuse_last(&mut self) {
        // Not FSAL: the last stage is `f` at u₆, not at y_new.
        self.stale = true;
    }

    fn interpolate(&self, theta: f64, _h: f64, y0: &[T], y1: &[T], out: &mut [T]) {
        let n = self.n;
        let th1 = 1.0 - theta;
        for i in 0..n {
            out[i] = y0[i] * th1 + (y1[i] + (self.kd[i] + self.kd[n + i] * theta) * th1) * theta;
        }
    }

    fn push_segment(&self, y0: &[T], y1: &[T], data: &mut Vec<T>) {
        // The cubic p(θ) = (1−θ)y0 + θ(y1 + (1−θ)(κ₁ + θκ₂)) as a Hermite
        // segment: p'(0) = y1 − y0 + κ₁, p'(1) = y1 − y0 − κ₁ − κ₂ (per θ).
        let n = self.n;
        let inv_h = 1.0 / self.h_last;
        let (kd1, kd2) = self.kd.split_at(n);
        data.extend_from_slice(y0);
        data.extend_from_slice(y1);
        data.extend((0..n).map(|i| (y1[i] - y0[i] + kd1[i]) * inv_h));
        data.extend((0..n).map(|i| (y1[i] - y0[i] - kd1[i] - kd2[i]) * inv_h));
    }

    /// `[y₀ | k₁ … k₆ | L\U of W | row interchanges]`.
    fn tape_len(n: usize) -> usize {
        (1 + STAGES) * n + n * n + n
    }

    fn record(&self, y0: &[T], tape: &mut Vec<f64>) {
        let (lu, perm) = self.lu.factors();
        tape.extend(y0.iter().chain(&self.k).map(Scalar::value));
        tape.extend_from_slice(lu);
        tape.extend(perm.iter().map(|&p| p as f64));
    }
}

/// The reverse step of Rodas4: the exact discrete adjoint of its values
/// (the `f64` scheme with `J` and `f_t` at the step start).
///
/// With `λₛ = W⁻ᵀ k̄ₛ` for the stages from the last: the right-hand side
/// of stage `s` pulls `λₛ` back through `f` at `uₛ` ([`Pullback::vjp`]),
/// into `ȳ₀` and the earlier stages through `uₛ = y₀ + Σ aₛⱼkⱼ`, and the
/// coupling terms give `k̄ⱼ += (Cₛⱼ/h)·λₛ` and `f̄_t += h·dₛ·λₛ`. `W = I/(hγ)
/// − J(y₀)` and `f_t(y₀)` depend on the step start and the parameters:
/// `dkₛ = W⁻¹·dJ·kₛ` adds `∇ Σₛ λₛᵀ·J·kₛ`, and `f_t` adds `∇ f̄_tᵀ·f_t`,
/// both second derivatives of `f`, from differences of exact
/// vector–Jacobian products ([`Pullback::second_order`]). The sum `Σₛ λₛᵀ·J·kₛ` is `Σⱼ m̄ⱼᵀ·J·eⱼ`
/// with `m̄ⱼ = Σₛ λₛ·kₛⱼ`, which takes `n` directions instead of six when
/// there are fewer than six states. The transposed solves reuse the taped
/// LU factors of `W`.
#[derive(Debug, Clone)]
pub(crate) struct Rodas4Reverse {
    k_bar: Vec<f64>,
    /// `λₛ`, stage after stage.
    lambda: Vec<f64>,
    y0_bar: Vec<f64>,
    ft_bar: Vec<f64>,
    u: Vec<f64>,
    u_bar: Vec<f64>,
    perm: Vec<usize>,
    /// The weights `m̄ⱼ` of the unit directions (fewer states than stages).
    m_bar: Vec<f64>,
    units: Vec<f64>,
}

impl ReverseStep for Rodas4Reverse {
    fn with_states(n: usize) -> Self {
        let mut units = vec![0.0; n * n];
        for j in 0..n {
            units[j * n + j] = 1.0;
        }
        Rodas4Reverse {
            k_bar: vec![0.0; STAGES * n],
            lambda: vec![0.0; STAGES * n],
            y0_bar: vec![0.0; n],
            ft_bar: vec![0.0; n],
            u: vec![0.0; n],
            u_bar: vec![0.0; n],
            perm: vec![0; n],
            m_bar: vec![0.0; n * n],
            units,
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
        let n = y_bar.len();
        let h = st.h;
        let (y0, rest) = tape.split_at(n);
        let (k, rest) = rest.split_at(STAGES * n);
        let (lu, perm) = rest.split_at(n * n);
        for (p, &v) in self.perm.iter_mut().zip(perm) {
            *p = v as usize;
        }
        let Rodas4Reverse {
            k_bar,
            lambda,
            y0_bar,
            ft_bar,
            u,
            u_bar,
            perm,
            m_bar,
            units,
        } = self;
        k_bar.fill(0.0);
        y0_bar.fill(0.0);
        ft_bar.fill(0.0);
        // The interpolant (1−θ)y₀ + θ(y₁ + (1−θ)(κ₁ + θκ₂)), κᵢ = Σ Hᵢⱼkⱼ.
        for &(theta, s_bar) in saves {
            let th1 = 1.0 - theta;
            add(y0_bar, s_bar, th1);
            add(y_bar, s_bar, theta);
            for j in 0..STAGES - 1 {
                let c = theta * th1 * (H[0][j] + theta * H[1][j]);
                add(&mut k_bar[j * n..(j + 1) * n], s_bar, c);
            }
        }
        // y₁ = u₆ + k₆.
        add(&mut k_bar[(STAGES - 1) * n..], y_bar, 1.0);
        for s in (0..STAGES).rev() {
            let lam = &mut lambda[s * n..(s + 1) * n];
            lam.copy_from_slice(&k_bar[s * n..(s + 1) * n]);
            solve_transposed(lu, perm, lam);
            let lam = &lambda[s * n..(s + 1) * n];
            if s == 0 {
                pb.vjp(st.t_first, y0, lam, u_bar)?;
            } else {
                stage_argument(s, y0, k, u);
                let ts = if C[s] == 1.0 {
                    st.t_end
                } else {
                    st.t + C[s] * h
                };
                pb.vjp(ts, u, lam, u_bar)?;
                if s == STAGES - 1 {
                    add(u_bar, y_bar, 1.0);
                }
                for (j, &a) in A[s][..s].iter().enumerate() {
                    add(&mut k_bar[j * n..(j + 1) * n], u_bar, a);
                }
                for (j, &c) in CC[s][..s].iter().enumerate() {
                    add(&mut k_bar[j * n..(j + 1) * n], lam, c / h);
                }
            }
            add(y0_bar, u_bar, 1.0);
            add(ft_bar, lam, h * D[s]);
        }
        // The derivatives of J (through every stage) and of f_t.
        let mut pairs: Vec<(Along<'_>, &[f64])> = Vec::with_capacity(STAGES + 1);
        if n < STAGES {
            m_bar.fill(0.0);
            for s in 0..STAGES {
                for j in 0..n {
                    add(
                        &mut m_bar[j * n..(j + 1) * n],
                        &lambda[s * n..(s + 1) * n],
                        k[s * n + j],
                    );
                }
            }
            for j in 0..n {
                pairs.push((
                    Along::State(&units[j * n..(j + 1) * n]),
                    &m_bar[j * n..(j + 1) * n],
                ));
            }
        } else {
            for s in 0..STAGES {
                pairs.push((
                    Along::State(&k[s * n..(s + 1) * n]),
                    &lambda[s * n..(s + 1) * n],
                ));
            }
        }
        pairs.push((Along::Time, ft_bar));
        pb.second_order(st.t_first, y0, &pairs, y0_bar)?;
        y_bar.copy_from_slice(y0_bar);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{Forced, Growth, Linear, Oscillator, Prothero, Robertson, VanDerPol};
    use crate::{Options, Solver, Trajectory, solve};
    use num_dual::Dual64;

    const K: [f64; 3] = [0.04, 3e7, 1e4];

    fn rodas() -> Options {
        Options::default().solver(Solver::Rodas4)
    }

    #[test]
    fn tableau_is_consistent() {
        // Stiffly accurate: stage 6 is stage 5 plus k₅, both at c = 1.
        assert_eq!(&A[5][..4], &A[4][..4]);
        assert_eq!(A[5][4], 1.0);
        assert_eq!((C[4], C[5]), (1.0, 1.0));
        assert_eq!(D[0], GAMMA);
    }

    #[test]
    fn robertson_at_40_matches_the_reference_with_few_steps() {
        let opts = rodas().rtol(1e-8).atol(1e-12);
        let tr = solve(&Robertson, &(), &K, &[1.0, 0.0, 0.0], 0.0, 40.0, &opts).unwrap();
        let want = [0.7158271, 9.185535e-6, 0.2841637];
        let y = tr.final_state();
        for i in 0..3 {
            assert!(
                ((y[i] - want[i]) / want[i]).abs() < 1e-5,
                "y{} = {} vs {}",
                i + 1,
                y[i],
                want[i]
            );
        }
        let s = tr.stats();
        println!("Rodas4 Robertson rtol 1e-8: {s:?}");
        assert_eq!(s.jacobian_evaluations, s.accepted_steps);
        assert_eq!(s.lu_factorizations, s.accepted_steps + s.rejected_steps);
        assert!(s.accepted_steps < 500, "{s:?}");
        // Default tolerances too.
        let tr = solve(&Robertson, &(), &K, &[1.0, 0.0, 0.0], 0.0, 40.0, &rodas()).unwrap();
        let y = tr.final_state();
        for i in 0..3 {
            assert!(((y[i] - want[i]) / want[i]).abs() < 1e-4, "default y{i}");
        }
        println!("Rodas4 Robertson default tolerances: {:?}", tr.stats());
        let rodas_steps = tr.stats().accepted_steps;
        // Tsit5 at the same (default) tolerances: limited by stability.
        let tsit = solve(
            &Robertson,
            &(),
            &K,
            &[1.0, 0.0, 0.0],
            0.0,
            40.0,
            &Options::default().max_steps(2_000_000),
        )
        .unwrap();
        println!("Tsit5 Robertson default tolerances: {:?}", tsit.stats());
        assert!(tsit.stats().accepted_steps > 50 * rodas_steps);
        let y = tsit.final_state();
        for i in 0..3 {
            assert!(((y[i] - want[i]) / want[i]).abs() < 1e-4, "Tsit5 y{i}");
        }
    }

    fn vdp(rtol: f64) -> Trajectory<f64> {
        let opts = rodas()
            .rtol(rtol)
            .atol(rtol * 1e-2)
            .saveat(vec![1614.0, 1700.0, 3228.0])
            .max_steps(200_000);
        solve(&VanDerPol, &(), &[1000.0], &[2.0, 0.0], 0.0, 3228.0, &opts).unwrap()
    }

    #[test]
    fn van_der_pol_mu_1000_over_two_periods() {
        let coarse = vdp(1e-6);
        let tight = vdp(1e-10);
        println!("VdP Rodas4 rtol 1e-6: {:?}", coarse.stats());
        println!("VdP Rodas4 rtol 1e-10: {:?}", tight.stats());
        // Early in the second period (slow branch near x = 2).
        let (a, b) = (coarse.saved(1), tight.saved(1));
        println!("VdP at t = 1700: {a:?} vs {b:?}");
        assert!(b[0] > 1.5 && b[0] < 2.0, "{b:?}");
        assert!((a[0] - b[0]).abs() < 1e-4 * b[0].abs(), "{a:?} vs {b:?}");
        assert!(
            (a[1] - b[1]).abs() < 1e-4 * b[1].abs() + 1e-8,
            "{a:?} vs {b:?}"
        );
        assert!(coarse.stats().accepted_steps < 5_000);
    }

    /// Relative error at t = 5 of `x' = 3x cos t` (`x = e^{3 sin t}`) with `n` steps.
    fn fixed_step_error(n: usize) -> f64 {
        let h = 5.0 / n as f64;
        let opts = rodas().adaptive(false).initial_step(h);
        let tr = solve(&Growth, &(), &[3.0], &[1.0], 0.0, 5.0, &opts).unwrap();
        let s = tr.stats();
        assert_eq!(s.accepted_steps, n);
        assert_eq!(s.jacobian_evaluations, n);
        assert_eq!(s.lu_factorizations, n);
        assert_eq!(s.derivative_evaluations, 6 * n, "f at the start + 5 stages");
        let exact = (3.0 * 5f64.sin()).exp();
        (tr.final_state()[0] - exact).abs() / exact
    }

    #[test]
    fn converges_with_order_four() {
        let errs: Vec<f64> = [40, 80, 160, 320]
            .iter()
            .map(|&n| fixed_step_error(n))
            .collect();
        println!("Rodas4 fixed-step errors {errs:?}");
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(
                (3.7..=4.4).contains(&order),
                "observed order {order} from errors {errs:?}"
            );
        }
    }

    #[test]
    fn dense_output_is_third_order_and_stored_exactly() {
        // Oscillator with fixed steps: the dense output at mid-steps.
        let err_at = |n: usize| {
            let h = 2.0 / n as f64;
            let mids: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) * h).collect();
            let opts = rodas().adaptive(false).initial_step(h).saveat(mids.clone());
            let tr = solve(&Oscillator, &(), &[1.0, 1.0], &[1.0, 0.0], 0.0, 2.0, &opts).unwrap();
            let mut x = [0.0; 2];
            let mut worst: f64 = 0.0;
            for (k, &t) in mids.iter().enumerate() {
                worst = worst.max((tr.saved(k)[0] - t.cos()).abs());
                // The stored (Hermite) form agrees with the method's interpolant.
                tr.interpolate(t, &mut x).unwrap();
                assert!((x[0] - tr.saved(k)[0]).abs() < 1e-13);
                assert!((x[1] - tr.saved(k)[1]).abs() < 1e-13);
            }
            worst
        };
        let errs: Vec<f64> = [20, 40, 80].iter().map(|&n| err_at(n)).collect();
        println!("Rodas4 dense-output errors {errs:?}");
        for w in errs.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 2.7, "dense output order {order} from {errs:?}");
        }
    }

    #[test]
    fn stiff_non_autonomous_problem_with_large_steps() {
        // λ = −1e6: Tsit5 would need ~1e6 steps; Rodas4 is limited by accuracy.
        let opts = rodas().rtol(1e-6).atol(1e-9).tstops(vec![1.0]);
        let tr = solve(&Prothero, &(), &[-1e6], &[0.0], 0.0, 2.0, &opts).unwrap();
        let e = (tr.final_state()[0] - 2f64.sin()).abs();
        assert!(e < 1e-7, "error {e:e}");
        assert!(tr.stats().accepted_steps < 200, "{:?}", tr.stats());
        assert!(tr.times().contains(&1.0));
        println!("Prothero–Robinson λ = −1e6: {:?}", tr.stats());
    }

    #[test]
    fn sensitivity_of_a_linear_problem_matches_the_analytic_one() {
        // x' = p x + 1: ∂x(1)/∂p analytic (see the Tsit5 test).
        let (p, x0) = (-50.0, 0.4);
        let opts = rodas().rtol(1e-8).atol(1e-10);
        let tr = solve(
            &Linear,
            &(),
            &[Dual64::new(p, 1.0)],
            &[Dual64::from(x0)],
            0.0,
            1.0,
            &opts,
        )
        .unwrap();
        let x1 = tr.final_state()[0];
        let e = p.exp();
        let value = (x0 + 1.0 / p) * e - 1.0 / p;
        let dxdp = (x0 + 1.0 / p) * e - e / (p * p) + 1.0 / (p * p);
        assert!((x1.re - value).abs() < 1e-8 * value.abs());
        assert!(
            (x1.eps - dxdp).abs() < 1e-7 * dxdp.abs(),
            "{} vs {dxdp}",
            x1.eps
        );
        // With the values-only norm the dual solve takes the steps of the
        // f64 solve, and its values are those of the f64 solve.
        let vo = opts.error_norm(crate::ErrorNorm::ValuesOnly);
        let plain = solve(&Linear, &(), &[p], &[x0], 0.0, 1.0, &vo).unwrap();
        let dual = solve(
            &Linear,
            &(),
            &[Dual64::new(p, 1.0)],
            &[Dual64::from(x0)],
            0.0,
            1.0,
            &vo,
        )
        .unwrap();
        assert_eq!(plain.stats().accepted_steps, dual.stats().accepted_steps);
        assert_eq!(plain.final_state()[0], dual.final_state()[0].re);
    }

    #[test]
    fn sensitivity_of_a_forced_problem_needs_the_time_derivative_partials() {
        // x' = −x + a sin(w t), a = 0: ∂f/∂t is 0 in value but a·w·cos(w t)
        // in its derivative part along a.
        let w = 20.0f64;
        let opts = rodas().rtol(1e-8).atol(1e-10);
        let p = [Dual64::new(0.0, 1.0), Dual64::from(w)];
        let tr = solve(&Forced, &(), &p, &[Dual64::from(1.0)], 0.0, 3.0, &opts).unwrap();
        let t = 3.0f64;
        let exact = ((w * t).sin() - w * (w * t).cos() + w * (-t).exp()) / (1.0 + w * w);
        let got = tr.final_state()[0].eps;
        println!("Forced ∂x/∂a: {got} vs {exact}, {:?}", tr.stats());
        assert!((got - exact).abs() < 1e-7, "{got} vs {exact}");
        assert!((tr.final_state()[0].re - (-t).exp()).abs() < 1e-8);
    }

    #[test]
    fn robertson_sensitivity_matches_finite_differences() {
        // ∂y(40)/∂k1 in Dual64 vs central differences of f64 solves.
        let opts = rodas().rtol(1e-9).atol(1e-13).saveat(vec![40.0]);
        let pd = [
            Dual64::new(K[0], 1.0),
            Dual64::from(K[1]),
            Dual64::from(K[2]),
        ];
        let x0 = [Dual64::from(1.0), Dual64::from(0.0), Dual64::from(0.0)];
        let tr = solve(&Robertson, &(), &pd, &x0, 0.0, 40.0, &opts).unwrap();
        println!("Robertson Dual64: {:?}", tr.stats());
        let plain = solve(&Robertson, &(), &K, &[1.0, 0.0, 0.0], 0.0, 40.0, &opts).unwrap();
        println!("Robertson f64, same options: {:?}", plain.stats());
        let yd = tr.final_state();
        let fd_opts = rodas().rtol(1e-12).atol(1e-16).max_steps(1_000_000);
        let y_at = |k1: f64| {
            let tr = solve(
                &Robertson,
                &(),
                &[k1, K[1], K[2]],
                &[1.0, 0.0, 0.0],
                0.0,
                40.0,
                &fd_opts,
            )
            .unwrap();
            tr.final_state().to_vec()
        };
        let dk = 1e-4 * K[0];
        let (yp, ym) = (y_at(K[0] + dk), y_at(K[0] - dk));
        for i in 0..3 {
            let fd = (yp[i] - ym[i]) / (2.0 * dk);
            println!("dy{}/dk1: dual {} vs fd {fd}", i + 1, yd[i].eps);
            assert!(
                (yd[i].eps - fd).abs() < 1e-4 * fd.abs(),
                "dy{}/dk1: {} vs {fd}",
                i + 1,
                yd[i].eps
            );
        }
    }

    #[test]
    fn a_singular_iteration_matrix_is_an_error_not_a_panic() {
        // x' = x/(hγ) makes W singular for the constant step h = 0.5·... :
        // J = 1/(hγ) with h = 0.4 → W = 0.
        let h = 0.4;
        let opts = rodas().adaptive(false).initial_step(h);
        let p = [1.0 / (h * GAMMA)];
        // Linear: x' = p x + 1 with p = 1/(hγ).
        match solve(&Linear, &(), &p, &[0.0], 0.0, 1.0, &opts) {
            Err(crate::SimError::Model { source, .. }) => {
                assert!(source.to_string().contains("singular"), "{source}")
            }
            other => panic!("expected a singular-matrix error, got {other:?}"),
        }
    }
}
