//! Jacobians of a model's right-hand side from dual numbers.
//!
//! The generated [`Model::derivatives`] is generic over the [`Scalar`], so
//! running it in `DualSVec64<8>` with the states (or parameters) seeded in
//! chunks of eight gives eight columns of `∂f/∂x` (or `∂f/∂p`) per call,
//! exact to rounding. [`JacobianWorkspace`] holds the dual-number buffers so
//! that repeated evaluations (one per step of a Rosenbrock method) do not
//! allocate; the free functions [`state_jacobian`], [`parameter_jacobian`]
//! and [`time_derivative`] build a workspace for a single call.
//!
//! An entry that comes out NaN or infinite is an error naming the state
//! derivative and the variable it is differentiated by, never an `Ok`.

use crate::error::{non_finite_cause, num};
use crate::{Model, ModelError, Scalar, Slots};
use num_dual::{Dual64, DualSVec64};

/// Number of directions per pass of the chunked forward mode.
pub(crate) const CHUNK: usize = 8;

type D = DualSVec64<CHUNK>;

/// Reusable buffers for Jacobians of one model (sized on first use).
#[derive(Debug, Clone, Default)]
pub(crate) struct JacobianWorkspace {
    x: Vec<D>,
    p: Vec<D>,
    dx: Vec<D>,
    x1: Vec<Dual64>,
    p1: Vec<Dual64>,
    dx1: Vec<Dual64>,
    /// Number of calls of the model's `derivatives` made so far.
    pub evaluations: usize,
}

fn dims<M: Model>(x: &[f64], p: &[f64]) -> Result<usize, ModelError> {
    let n = M::STATES.len();
    if x.len() != n {
        return Err(ModelError::Dimension {
            argument: "states",
            expected: n,
            given: x.len(),
        });
    }
    if p.len() < M::PARAMETERS.len() {
        return Err(ModelError::Dimension {
            argument: "parameters",
            expected: M::PARAMETERS.len(),
            given: p.len(),
        });
    }
    Ok(n)
}

fn fill<T: Scalar>(buf: &mut Vec<T>, src: &[f64]) {
    buf.clear();
    buf.extend(src.iter().map(|&v| T::constant(v)));
}

fn seed(v: f64, k: usize) -> D {
    let mut e = [0.0; CHUNK];
    e[k] = 1.0;
    D::with_partials(v, &e)
}

/// Writes the partials of `dx` (directions `0..c1 - c0`) into columns
/// `c0..c1` of the row-major `out` with `cols` columns.
fn scatter(dx: &[D], out: &mut [f64], cols: usize, c0: usize, c1: usize) {
    for (i, d) in dx.iter().enumerate() {
        for c in c0..c1 {
            out[i * cols + c] = d.partial(c - c0);
        }
    }
}

/// Refuses the first non-finite entry of the row-major `entries` (`cols`
/// columns, one row per state derivative) of `matrix`, naming the entry, the
/// state derivative of its row and `column(c)`, what its column
/// differentiates by.
fn finite<M: Model>(
    entries: &[f64],
    cols: usize,
    t: f64,
    matrix: &str,
    column: impl Fn(usize) -> String,
) -> Result<(), ModelError> {
    match entries.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(e) => {
            let (i, c) = (e / cols, e % cols);
            Err(ModelError::Evaluation {
                message: format!(
                    "{matrix} entry [{i}][{c}], ∂der(`{}`)/∂({}) at t = {}, is {}",
                    M::STATES[i],
                    column(c),
                    num(t),
                    non_finite_cause(entries[e])
                ),
            })
        }
    }
}

impl JacobianWorkspace {
    /// An empty workspace; buffers grow to the model's size on first use.
    pub fn new() -> Self {
        Self::default()
    }

    /// `out[i·n + j] = ∂f_i/∂x_j` at `(t, x, p)`, row-major `n×n`, in
    /// `⌈n/8⌉` evaluations of the model in `DualSVec64<8>`.
    pub fn state_jacobian<M: Model, S: Slots>(
        &mut self,
        model: &M,
        slots: &S,
        t: f64,
        x: &[f64],
        p: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = dims::<M>(x, p)?;
        if out.len() != n * n {
            return Err(ModelError::Dimension {
                argument: "Jacobian entries",
                expected: n * n,
                given: out.len(),
            });
        }
        fill(&mut self.x, x);
        fill(&mut self.p, p);
        self.dx.clear();
        self.dx.resize(n, D::from(0.0));
        for j0 in (0..n).step_by(CHUNK) {
            let j1 = (j0 + CHUNK).min(n);
            for (k, (xd, &xv)) in self.x[j0..j1].iter_mut().zip(&x[j0..j1]).enumerate() {
                *xd = seed(xv, k);
            }
            self.evaluations += 1;
            let r = model.derivatives(D::from(t), &self.x, &self.p, slots, &mut self.dx);
            for (xd, &xv) in self.x[j0..j1].iter_mut().zip(&x[j0..j1]) {
                *xd = D::from(xv);
            }
            r?;
            scatter(&self.dx, out, n, j0, j1);
        }
        finite::<M>(out, n, t, "the state Jacobian", |c| {
            format!("state `{}`", M::STATES[c])
        })
    }

    /// `out[i·m + k] = ∂f_i/∂p_{params[k]}` at `(t, x, p)`, row-major `n×m`
    /// with `m = params.len()`, in `⌈m/8⌉` evaluations.
    #[allow(clippy::too_many_arguments)]
    pub fn parameter_jacobian<M: Model, S: Slots>(
        &mut self,
        model: &M,
        slots: &S,
        t: f64,
        x: &[f64],
        p: &[f64],
        params: &[usize],
        out: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = dims::<M>(x, p)?;
        let m = params.len();
        if out.len() != n * m {
            return Err(ModelError::Dimension {
                argument: "Jacobian entries",
                expected: n * m,
                given: out.len(),
            });
        }
        if let Some(&bad) = params.iter().find(|&&k| k >= p.len()) {
            return Err(ModelError::Evaluation {
                message: format!(
                    "parameter index {bad} is out of range ({} parameters)",
                    p.len()
                ),
            });
        }
        fill(&mut self.x, x);
        fill(&mut self.p, p);
        self.dx.clear();
        self.dx.resize(n, D::from(0.0));
        for k0 in (0..m).step_by(CHUNK) {
            let k1 = (k0 + CHUNK).min(m);
            // A parameter listed twice gets both seeds (its columns are equal).
            for k in k0..k1 {
                let q = params[k];
                let mut e = [0.0; CHUNK];
                for (kk, &qq) in params.iter().enumerate().take(k1).skip(k0) {
                    if qq == q {
                        e[kk - k0] = 1.0;
                    }
                }
                self.p[q] = D::with_partials(p[q], &e);
            }
            self.evaluations += 1;
            let r = model.derivatives(D::from(t), &self.x, &self.p, slots, &mut self.dx);
            for &q in &params[k0..k1] {
                self.p[q] = D::from(p[q]);
            }
            r?;
            scatter(&self.dx, out, m, k0, k1);
        }
        finite::<M>(
            out,
            m,
            t,
            "the parameter Jacobian",
            |c| match M::PARAMETERS.get(params[c]) {
                Some(name) => format!("parameter `{name}`"),
                None => format!("parameter entry {}", params[c]),
            },
        )
    }

    /// `dfdt[i] = ∂f_i/∂t` at `(t, x, p)` (zero for an autonomous model),
    /// with one evaluation in `Dual64` seeded on time; writes `f(t, x)` into
    /// `f` when given.
    #[allow(clippy::too_many_arguments)]
    pub fn time_derivative<M: Model, S: Slots>(
        &mut self,
        model: &M,
        slots: &S,
        t: f64,
        x: &[f64],
        p: &[f64],
        dfdt: &mut [f64],
        f: Option<&mut [f64]>,
    ) -> Result<(), ModelError> {
        let n = dims::<M>(x, p)?;
        if dfdt.len() != n {
            return Err(ModelError::Dimension {
                argument: "time derivatives",
                expected: n,
                given: dfdt.len(),
            });
        }
        fill(&mut self.x1, x);
        fill(&mut self.p1, p);
        self.dx1.clear();
        self.dx1.resize(n, Dual64::from(0.0));
        self.evaluations += 1;
        model.derivatives(
            Dual64::new(t, 1.0),
            &self.x1,
            &self.p1,
            slots,
            &mut self.dx1,
        )?;
        for (d, v) in dfdt.iter_mut().zip(&self.dx1) {
            *d = v.eps;
        }
        if let Some(f) = f {
            for (o, v) in f.iter_mut().zip(&self.dx1) {
                *o = v.re;
            }
        }
        finite::<M>(dfdt, 1, t, "the time derivative", |_| "time".into())
    }
}

/// `∂f/∂x` at `(t, x, p)` into `out` (row-major `n×n`, `out[i·n + j] =
/// ∂f_i/∂x_j`). Allocates a [`JacobianWorkspace`]; reuse one for repeated calls.
pub fn state_jacobian<M: Model, S: Slots>(
    model: &M,
    slots: &S,
    t: f64,
    x: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<(), ModelError> {
    JacobianWorkspace::new().state_jacobian(model, slots, t, x, p, out)
}

/// `∂f/∂p` for the parameters `params` (indices into `p`) at `(t, x, p)`
/// into `out` (row-major `n×m`, `out[i·m + k] = ∂f_i/∂p_{params[k]}`).
pub fn parameter_jacobian<M: Model, S: Slots>(
    model: &M,
    slots: &S,
    t: f64,
    x: &[f64],
    p: &[f64],
    params: &[usize],
    out: &mut [f64],
) -> Result<(), ModelError> {
    JacobianWorkspace::new().parameter_jacobian(model, slots, t, x, p, params, out)
}

/// `∂f/∂t` at `(t, x, p)` into `dfdt`.
pub fn time_derivative<M: Model, S: Slots>(
    model: &M,
    slots: &S,
    t: f64,
    x: &[f64],
    p: &[f64],
    dfdt: &mut [f64],
) -> Result<(), ModelError> {
    JacobianWorkspace::new().time_derivative(model, slots, t, x, p, dfdt, None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{Blowup, Chain, Forced, Oscillator, VanDerPol};

    const NS: usize = 11;

    fn f<M: Model>(m: &M, t: f64, x: &[f64], p: &[f64]) -> Vec<f64> {
        let mut dx = vec![0.0; x.len()];
        m.derivatives(t, x, p, &(), &mut dx).unwrap();
        dx
    }

    fn close(a: f64, b: f64, what: &str) {
        let tol = 1e-7 * b.abs().max(1e-3);
        assert!(
            (a - b).abs() <= tol,
            "{what}: {a} vs finite differences {b}"
        );
    }

    fn check_model<M: Model>(m: &M, t: f64, x: &[f64], p: &[f64]) {
        let n = x.len();
        let mut ws = JacobianWorkspace::new();
        let mut j = vec![0.0; n * n];
        ws.state_jacobian(m, &(), t, x, p, &mut j).unwrap();
        assert_eq!(ws.evaluations, n.div_ceil(CHUNK));
        for c in 0..n {
            let h = 1e-5 * x[c].abs().max(1.0);
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[c] += h;
            xm[c] -= h;
            let (fp, fm) = (f(m, t, &xp, p), f(m, t, &xm, p));
            for r in 0..n {
                close(
                    j[r * n + c],
                    (fp[r] - fm[r]) / (2.0 * h),
                    &format!("J[{r}][{c}]"),
                );
            }
        }
        let params: Vec<usize> = (0..p.len()).rev().collect();
        let mut jp = vec![0.0; n * params.len()];
        ws.parameter_jacobian(m, &(), t, x, p, &params, &mut jp)
            .unwrap();
        for (k, &q) in params.iter().enumerate() {
            let h = 1e-5 * p[q].abs().max(1.0);
            let (mut pp, mut pm) = (p.to_vec(), p.to_vec());
            pp[q] += h;
            pm[q] -= h;
            let (fp, fm) = (f(m, t, x, &pp), f(m, t, x, &pm));
            for r in 0..n {
                close(
                    jp[r * params.len() + k],
                    (fp[r] - fm[r]) / (2.0 * h),
                    &format!("dF[{r}]/dp[{q}]"),
                );
            }
        }
        let mut dt = vec![0.0; n];
        let mut fv = vec![0.0; n];
        ws.time_derivative(m, &(), t, x, p, &mut dt, Some(&mut fv))
            .unwrap();
        assert_eq!(fv, f(m, t, x, p));
        let h = 1e-5 * t.abs().max(1.0);
        let (fp, fm) = (f(m, t + h, x, p), f(m, t - h, x, p));
        for r in 0..n {
            close(dt[r], (fp[r] - fm[r]) / (2.0 * h), &format!("dF[{r}]/dt"));
        }
    }

    #[test]
    fn jacobians_match_central_differences() {
        let x: Vec<f64> = (0..NS).map(|i| 0.3 + 0.17 * i as f64).collect();
        check_model(&Chain, 0.8, &x, &[0.7, 0.3, 1.1]);
        check_model(&Oscillator, 0.0, &[0.4, -1.2], &[1.0, 2.5]);
        check_model(&Forced, 1.3, &[0.5], &[0.8, 3.0]);
    }

    #[test]
    fn free_functions_and_dimension_errors() {
        let mut j = [0.0; 4];
        state_jacobian(&Oscillator, &(), 0.0, &[1.0, 0.0], &[1.0, 4.0], &mut j).unwrap();
        assert_eq!(j, [0.0, 1.0, -4.0, 0.0]);
        let mut jp = [0.0; 2];
        parameter_jacobian(
            &Oscillator,
            &(),
            0.0,
            &[2.0, 0.0],
            &[1.0, 4.0],
            &[1],
            &mut jp,
        )
        .unwrap();
        assert_eq!(jp, [0.0, -2.0]);
        // A parameter listed twice gets two equal columns.
        let mut jp2 = [0.0; 4];
        parameter_jacobian(
            &Oscillator,
            &(),
            0.0,
            &[2.0, 0.0],
            &[1.0, 4.0],
            &[1, 1],
            &mut jp2,
        )
        .unwrap();
        assert_eq!(jp2, [0.0, 0.0, -2.0, -2.0]);
        let mut dt = [1.0; 2];
        time_derivative(&Oscillator, &(), 0.0, &[2.0, 0.0], &[1.0, 4.0], &mut dt).unwrap();
        assert_eq!(dt, [0.0, 0.0]);
        assert!(matches!(
            state_jacobian(&Oscillator, &(), 0.0, &[1.0], &[1.0, 4.0], &mut j),
            Err(ModelError::Dimension {
                argument: "states",
                ..
            })
        ));
        assert!(matches!(
            state_jacobian(
                &Oscillator,
                &(),
                0.0,
                &[1.0, 0.0],
                &[1.0, 4.0],
                &mut [0.0; 3]
            ),
            Err(ModelError::Dimension { .. })
        ));
        assert!(matches!(
            parameter_jacobian(
                &Oscillator,
                &(),
                0.0,
                &[1.0, 0.0],
                &[1.0, 4.0],
                &[2],
                &mut jp
            ),
            Err(ModelError::Evaluation { .. })
        ));
    }

    fn message(r: Result<(), ModelError>) -> String {
        match r {
            Err(ModelError::Evaluation { message }) => message,
            other => panic!("expected an evaluation error, got {other:?}"),
        }
    }

    #[test]
    fn non_finite_entries_are_errors_naming_the_entry() {
        // der(v) = mu (1 - x²) v - x at a finite x = 1e200, v = 0: x² is
        // inf, and inf · 0 makes ∂der(v)/∂x and ∂der(v)/∂mu NaN.
        let (x, p) = ([1e200, 0.0], [1000.0]);
        let nan = "NaN: an operation outside its domain, such as sqrt or log of a negative number, \
                   0/0 or inf - inf";
        let mut j = [0.0; 4];
        assert_eq!(
            message(state_jacobian(&VanDerPol, &(), 0.5, &x, &p, &mut j)),
            format!("the state Jacobian entry [1][0], ∂der(`v`)/∂(state `x`) at t = 0.5, is {nan}")
        );
        let mut jp = [0.0; 2];
        assert_eq!(
            message(parameter_jacobian(
                &VanDerPol,
                &(),
                0.0,
                &x,
                &p,
                &[0],
                &mut jp
            )),
            format!(
                "the parameter Jacobian entry [1][0], ∂der(`v`)/∂(parameter `mu`) at t = 0, is {nan}"
            )
        );
        // der(b) = sqrt(0.5 - time): a vertical tangent at t = 0.5.
        let mut dt = [0.0; 2];
        assert_eq!(
            message(time_derivative(
                &Blowup,
                &(),
                0.5,
                &[1.0, 0.0],
                &[],
                &mut dt
            )),
            "the time derivative entry [1][0], ∂der(`b`)/∂(time) at t = 0.5, is infinite: \
             a division by zero or an overflow"
        );
    }
}
