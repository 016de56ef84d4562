//! Solving a model's initial equations for the states they determine.
//!
//! The macro matches each initial equation to a state without `init`
//! ([`crate::Structure::starts`]) and generates their residuals,
//! [`Model::initial_residuals`], which read every quantity (`der(x)`,
//! algebraic variables) from the model's causalized code: at the start
//! time the initial equations are `G(x_s; x_f, p, t0) = 0` in the solved
//! states `x_s`, the fixed states `x_f` and the parameters `p`.
//!
//! [`solve_initial`] runs a damped Newton method in `f64` from the guesses
//! in the initial state (the `start` values, 0 without), with the Jacobian
//! `G_x` from one dual-number evaluation per solved state, and then one
//! Newton step in the caller's scalar at the solution,
//! `x_s = x* − G_x⁻¹·G(x*; x_f, p)`: its value is `x*` (to rounding) and
//! its derivative parts are `−G_x⁻¹·(∂G/∂x_f·ẋ_f + ∂G/∂p·ṗ)`, exactly the
//! implicit function theorem's, so gradients and the adjoint see how the
//! steady state moves with the parameters.

use crate::linalg::lu::Lu;
use crate::{Model, ModelError, Scalar, Slots};
use num_dual::Dual64;

/// Newton iterations before the initial equations count as not converged.
pub const MAX_INITIAL_ITERATIONS: usize = 50;

/// Replaces the states of `x0` that the initial equations determine by
/// their solution at `t0` (the other states, and the whole of `x0` for a
/// model without initial equations, are left as they are); the entries of
/// `x0` being replaced are the Newton guesses.
///
/// A singular iteration matrix, a non-finite residual or no convergence
/// within [`MAX_INITIAL_ITERATIONS`] is an error naming the initial
/// equations and the states they determine.
pub fn solve_initial<M: Model, S: Slots, T: Scalar>(
    model: &M,
    t0: f64,
    p: &[T],
    slots: &S,
    x0: &mut [T],
) -> Result<(), ModelError> {
    let structure = model.structure();
    let solved: Vec<usize> = structure.solved_starts().iter().map(|&(k, _)| k).collect();
    if solved.is_empty() {
        return Ok(());
    }
    let system = System {
        model,
        slots,
        t0,
        p: p.iter().map(Scalar::value).collect(),
        solved: &solved,
    };
    let mut x: Vec<f64> = x0.iter().map(Scalar::value).collect();
    let lu = system.newton(&mut x)?;
    // One Newton step in T at the solution, with the f64 matrix there.
    let mut xt = x0.to_vec();
    for &k in &solved {
        xt[k] = T::from(x[k]);
    }
    let mut step = vec![T::zero(); solved.len()];
    model.initial_residuals(T::from(t0), &xt, p, slots, &mut step)?;
    lu.solve(&mut step);
    for (&k, s) in solved.iter().zip(step) {
        x0[k] = xt[k] - s;
    }
    Ok(())
}

/// The initial equations at fixed parameters in `f64`, as a function of
/// the solved states.
struct System<'a, M, S> {
    model: &'a M,
    slots: &'a S,
    t0: f64,
    p: Vec<f64>,
    /// The positions of the solved states in the state vector.
    solved: &'a [usize],
}

impl<M: Model, S: Slots> System<'_, M, S> {
    /// The residuals at the state `x` and their Jacobian in the solved
    /// states (row-major), one dual evaluation per solved state.
    fn eval(&self, x: &[f64]) -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        let n = self.solved.len();
        let p: Vec<Dual64> = self.p.iter().map(|&v| Dual64::from(v)).collect();
        let mut xd: Vec<Dual64> = x.iter().map(|&v| Dual64::from(v)).collect();
        let (mut r, mut jac) = (vec![0.0; n], vec![0.0; n * n]);
        let mut rd = vec![Dual64::from(0.0); n];
        for (j, &k) in self.solved.iter().enumerate() {
            xd[k] = Dual64::new(x[k], 1.0);
            (self.model).initial_residuals(Dual64::from(self.t0), &xd, &p, self.slots, &mut rd)?;
            xd[k] = Dual64::from(x[k]);
            for (i, v) in rd.iter().enumerate() {
                r[i] = v.re;
                jac[i * n + j] = v.eps;
            }
        }
        Ok((r, jac))
    }

    /// Damped Newton on the solved states of `x` (which hold the guesses,
    /// and the solution on return); the factorised matrix at the solution.
    ///
    /// Converged means a full step smaller than `1e-10·(1 + |x|)` in every
    /// solved state, as for the model's algebraic loops.
    fn newton(&self, x: &mut [f64]) -> Result<Lu<f64>, ModelError> {
        let n = self.solved.len();
        let mut lu = Lu::new(n);
        let (mut r, mut jac) = self.eval(x)?;
        for _ in 0..MAX_INITIAL_ITERATIONS {
            let r_norm = norm(&r);
            if !r_norm.is_finite() {
                break;
            }
            lu.matrix_mut().copy_from_slice(&jac);
            lu.factor_in_place()
                .map_err(|e| self.singular(self.solved[e.column], x))?;
            let mut step = r.clone();
            lu.solve(&mut step);
            let small = (self.solved.iter().zip(&step))
                .all(|(&k, s)| s.abs() <= 1e-10 * (1.0 + x[k].abs()));
            // Halve the step until the residual norm decreases (a step this
            // small is taken whole: the iteration has converged).
            let mut lambda = 1.0;
            loop {
                let mut trial = x.to_vec();
                for (&k, s) in self.solved.iter().zip(&step) {
                    trial[k] -= lambda * s;
                }
                let (r_trial, jac_trial) = self.eval(&trial)?;
                let n_trial = norm(&r_trial);
                if small || (n_trial.is_finite() && n_trial < r_norm) || lambda < 1e-3 {
                    x.copy_from_slice(&trial);
                    (r, jac) = (r_trial, jac_trial);
                    break;
                }
                lambda *= 0.5;
            }
            if small {
                lu.matrix_mut().copy_from_slice(&jac);
                lu.factor_in_place()
                    .map_err(|e| self.singular(self.solved[e.column], x))?;
                return Ok(lu);
            }
        }
        Err(ModelError::InitialNotConverged {
            equations: self.model.structure().initial_equations.to_vec(),
            states: self.names(),
            residual_norm: norm(&r),
        })
    }

    /// The names of the solved states.
    fn names(&self) -> Vec<&'static str> {
        self.solved.iter().map(|&k| M::STATES[k]).collect()
    }

    /// The error of a singular matrix whose column of state `dependent`
    /// depends on the others, at the state `x`.
    fn singular(&self, dependent: usize, x: &[f64]) -> ModelError {
        ModelError::InitialSingular {
            equations: self.model.structure().initial_equations.to_vec(),
            states: self.names(),
            dependent: M::STATES[dependent],
            at: self.solved.iter().map(|&k| x[k]).collect(),
        }
    }
}

/// The Euclidean norm.
fn norm(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::DualSVec64;

    crate::model! {
        /// `der(x) = y` at the start: `a − b·x³ = y0`, so
        /// `x0 = ((a − y0)/b)^(1/3)`.
        model Cubic {
            param a = 2.0, b = 0.25;
            var x(start = 1.0), y(init = 0.5);
            equations { der(x) = a - b * x^3; der(y) = -y; }
            initial equations { der(x) = y; }
        }
    }

    #[test]
    fn newton_from_start_then_one_dual_step_gives_the_implicit_derivatives() {
        type D = DualSVec64<2>;
        // Derivative parts: with respect to a, and to the initial value of y.
        let p = [D::with_partials(2.0, &[1.0]), D::from(0.25)];
        let mut x0 = [D::from(1.0), D::with_partials(0.5, &[0.0, 1.0])];
        solve_initial(&Cubic, 0.0, &p, &(), &mut x0).unwrap();
        let x = 6f64.cbrt();
        let dx = 1.0 / (3.0 * 0.25 * x * x);
        assert!((x0[0].value() - x).abs() < 1e-14, "{}", x0[0].value());
        assert!(
            (x0[0].partial(0) - dx).abs() < 1e-12,
            "dx/da {}",
            x0[0].partial(0)
        );
        assert!(
            (x0[0].partial(1) + dx).abs() < 1e-12,
            "dx/dy0 {}",
            x0[0].partial(1)
        );
        assert_eq!(x0[1].value(), 0.5, "a state with init is left as it is");
    }

    #[test]
    fn a_vanishing_jacobian_is_an_error_naming_the_equations_and_the_point() {
        let mut x0 = [1.0, 0.5];
        let err = solve_initial(&Cubic, 0.0, &[2.0, 0.0], &(), &mut x0).unwrap_err();
        assert_eq!(
            err,
            ModelError::InitialSingular {
                equations: vec!["der(x) = y"],
                states: vec!["x"],
                dependent: "x",
                at: vec![1.0],
            }
        );
        assert_eq!(
            err.to_string(),
            "the initial equations (der(x) = y) have a singular Jacobian in the states x at x = 1: they do not determine `x` there; give `x` a `start` value away from this point, or an `init`"
        );
    }
}
