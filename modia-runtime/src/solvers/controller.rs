//! PI step-size controller (Gustafsson; Hairer & Wanner II, IV.2).
//!
//! The next step is `h · clamp(safety · err^(−β₁) · err_prev^(β₂), fac_min, fac_max)`
//! with `err` the error norm of this step (accepted when `err ≤ 1`) and
//! `err_prev` that of the last accepted step. The proportional term damps
//! the oscillation of step sizes a pure I-controller shows on problems that
//! limit the step by stability rather than accuracy, which is where the
//! grey-box models of this project run.

/// State of the PI controller for an embedded pair of error order `k`
/// (local error `O(h^k)`; 5 for Tsit5's 4th-order embedded method).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PiController {
    /// Exponent of the current error, `0.7 / k`.
    pub beta1: f64,
    /// Exponent of the previous error, `0.4 / k`.
    pub beta2: f64,
    /// Exponent on rejection (pure I-control), `1 / k`.
    pub beta_reject: f64,
    /// Safety factor (0.9).
    pub safety: f64,
    /// Smallest factor per step (0.2).
    pub fac_min: f64,
    /// Largest factor per step (10).
    pub fac_max: f64,
    err_prev: f64,
    rejected_last: bool,
}

impl PiController {
    /// A controller for a pair whose local error estimate is `O(h^k)`, with
    /// the usual constants (those of DifferentialEquations.jl's Tsit5).
    pub fn new(k: u32) -> Self {
        let k = f64::from(k);
        PiController {
            beta1: 0.7 / k,
            beta2: 0.4 / k,
            beta_reject: 1.0 / k,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            err_prev: 1e-4,
            rejected_last: false,
        }
    }

    /// Whether a step with error norm `err` is accepted (`err ≤ 1`; NaN is rejected).
    pub fn accepts(&self, err: f64) -> bool {
        err <= 1.0
    }

    /// The step size to try next after a step of size `h` with error norm
    /// `err`; `accepted` says whether that step was kept.
    ///
    /// After a rejection the step only shrinks, and the first step after a
    /// rejection does not grow (Hairer's rule against repeated rejections).
    pub fn next_step(&mut self, h: f64, err: f64, accepted: bool) -> f64 {
        if !accepted {
            self.rejected_last = true;
            if !err.is_finite() {
                return h * self.fac_min;
            }
            let fac = self.safety * err.powf(-self.beta_reject);
            return h * fac.clamp(self.fac_min, 1.0);
        }
        let e = err.max(1e-10);
        let fac = self.safety * e.powf(-self.beta1) * self.err_prev.powf(self.beta2);
        let fac_max = if self.rejected_last {
            1.0
        } else {
            self.fac_max
        };
        self.err_prev = err.max(1e-4);
        self.rejected_last = false;
        h * fac.clamp(self.fac_min, fac_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_on_small_errors_and_shrinks_on_large_ones() {
        let mut c = PiController::new(5);
        assert!((c.beta1 - 0.14).abs() < 1e-15 && (c.beta2 - 0.08).abs() < 1e-15);
        // err = 1e-4 on the first step: 0.9 · (1e-4)^(-0.14) · (1e-4)^0.08 = 0.9 · 10^0.24
        let h = c.next_step(1.0, 1e-4, true);
        assert!((h - 0.9 * 10f64.powf(0.24)).abs() < 1e-12, "{h}");
        // Tiny errors are capped at fac_max.
        assert_eq!(c.next_step(1.0, 0.0, true), 10.0);
        // A rejection with err = 32 shrinks by 0.9 / 2 (I-control, 1/5).
        assert!(!c.accepts(32.0));
        let h = c.next_step(1.0, 32.0, false);
        assert!((h - 0.45).abs() < 1e-12, "{h}");
        // The first accepted step after a rejection does not grow.
        assert_eq!(c.next_step(1.0, 1e-8, true), 1.0);
        // NaN is rejected with the smallest factor.
        assert!(!c.accepts(f64::NAN));
        assert_eq!(c.next_step(1.0, f64::NAN, false), 0.2);
    }
}
