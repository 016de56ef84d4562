//! Learning-rate schedules: how the step size of a first-order optimiser
//! ([`super::Adam`]) changes over the steps, to take large steps early and
//! small ones near the minimum.

use crate::error::num;
use std::f64::consts::PI;

/// The learning rate as a function of the number of steps taken; see
/// [`LearningRate::rate`] for the closed forms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum LearningRate {
    /// The base rate throughout.
    #[default]
    Constant,
    /// The rate times `factor` after every `every` steps.
    Step {
        /// Steps between two changes (at least 1).
        every: usize,
        /// Factor of each change (positive; below 1 to decay).
        factor: f64,
    },
    /// The rate times `decay` after each step.
    Exponential {
        /// Factor per step (positive; below 1 to decay).
        decay: f64,
    },
    /// Half a cosine from the base rate down to `min` over `steps` steps,
    /// then `min` (Loshchilov & Hutter's annealing, without restarts).
    Cosine {
        /// Length of the descent (at least 1).
        steps: usize,
        /// The final rate, in `[0, base]`.
        min: f64,
    },
    /// A linear rise over the first `steps` steps to the base rate, then
    /// the base rate: avoids large first steps while Adam's moments are
    /// still poor estimates.
    Warmup {
        /// Length of the rise (at least 1).
        steps: usize,
    },
}

impl LearningRate {
    /// The rate of the step after `k` steps (`k` = 0 for the first step),
    /// from the base rate `base`:
    ///
    /// - `Constant`: `base`;
    /// - `Step`: `base · factor^⌊k / every⌋`;
    /// - `Exponential`: `base · decay^k`;
    /// - `Cosine`: `min + (base − min) · (1 + cos(π · min(k, steps) / steps)) / 2`;
    /// - `Warmup`: `base · min(k + 1, steps) / steps`.
    ///
    /// Settings out of range give what the formula gives (e.g. NaN for
    /// `every` = 0); [`LearningRate::check`] refuses them.
    pub fn rate(&self, base: f64, k: usize) -> f64 {
        let power = |x: f64, n: usize| x.powi(i32::try_from(n).unwrap_or(i32::MAX));
        match *self {
            LearningRate::Constant => base,
            LearningRate::Step { every, factor } => match k.checked_div(every) {
                Some(changes) => base * power(factor, changes),
                None => f64::NAN,
            },
            LearningRate::Exponential { decay } => base * power(decay, k),
            LearningRate::Cosine { steps, min } => {
                let t = k.min(steps) as f64 / steps as f64;
                min + (base - min) * (1.0 + (PI * t).cos()) / 2.0
            }
            LearningRate::Warmup { steps } => base * (k + 1).min(steps) as f64 / steps as f64,
        }
    }

    /// Checks the settings against the base rate `base`; the message names
    /// the setting, its value and its range.
    pub fn check(&self, base: f64) -> Result<(), String> {
        let at_least_one = |name: &str, n: usize| {
            if n == 0 {
                Err(format!("the {name} is 0; it must be at least 1"))
            } else {
                Ok(())
            }
        };
        let positive = |name: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "the {name} is {}; it must be positive and finite",
                    num(x)
                ))
            }
        };
        match *self {
            LearningRate::Constant => Ok(()),
            LearningRate::Step { every, factor } => {
                at_least_one("step schedule's `every`", every)?;
                positive("step schedule's factor", factor)
            }
            LearningRate::Exponential { decay } => positive("exponential schedule's decay", decay),
            LearningRate::Cosine { steps, min } => {
                at_least_one("cosine schedule's `steps`", steps)?;
                if (0.0..=base).contains(&min) {
                    Ok(())
                } else {
                    Err(format!(
                        "the cosine schedule's minimum is {}; it must be in [0, {}] (the learning rate)",
                        num(min),
                        num(base)
                    ))
                }
            }
            LearningRate::Warmup { steps } => at_least_one("warm-up's `steps`", steps),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_follow_the_closed_forms() {
        let step = LearningRate::Step {
            every: 3,
            factor: 0.5,
        };
        let rates: Vec<f64> = (0..7).map(|k| step.rate(0.8, k)).collect();
        assert_eq!(rates, [0.8, 0.8, 0.8, 0.4, 0.4, 0.4, 0.2]);
        let exp = LearningRate::Exponential { decay: 0.9 };
        for k in [0, 1, 5, 40] {
            let expected = 0.1 * 0.9f64.powi(k as i32);
            // `powi` rounds differently when the compiler folds it than at
            // run time (by an ulp at k = 40 without cross-unit inlining).
            assert!((exp.rate(0.1, k) - expected).abs() <= 4.0 * f64::EPSILON * expected);
        }
        let cosine = LearningRate::Cosine {
            steps: 4,
            min: 0.01,
        };
        assert_eq!(cosine.rate(0.1, 0), 0.1);
        // cos(π/4) = √2/2: halfway between the mean and the base rate.
        let quarter = 0.01 + 0.09 * (1.0 + 0.5f64.sqrt()) / 2.0;
        assert!((cosine.rate(0.1, 1) - quarter).abs() < 1e-16);
        assert!((cosine.rate(0.1, 2) - 0.055).abs() < 1e-16);
        assert_eq!(cosine.rate(0.1, 4), 0.01);
        assert_eq!(cosine.rate(0.1, 100), 0.01);
        let warmup = LearningRate::Warmup { steps: 4 };
        let rates: Vec<f64> = (0..6).map(|k| warmup.rate(0.2, k)).collect();
        assert_eq!(rates, [0.05, 0.1, 0.15000000000000002, 0.2, 0.2, 0.2]);
        assert_eq!(LearningRate::Constant.rate(0.3, 1000), 0.3);
    }

    #[test]
    fn settings_out_of_range_are_named() {
        let refused = |s: LearningRate| s.check(0.1).unwrap_err();
        assert_eq!(
            refused(LearningRate::Step {
                every: 0,
                factor: 0.5
            }),
            "the step schedule's `every` is 0; it must be at least 1"
        );
        assert_eq!(
            refused(LearningRate::Step {
                every: 2,
                factor: -0.5
            }),
            "the step schedule's factor is -0.5; it must be positive and finite"
        );
        assert_eq!(
            refused(LearningRate::Exponential { decay: f64::NAN }),
            "the exponential schedule's decay is NaN; it must be positive and finite"
        );
        assert_eq!(
            refused(LearningRate::Cosine {
                steps: 10,
                min: 0.5
            }),
            "the cosine schedule's minimum is 0.5; it must be in [0, 0.1] (the learning rate)"
        );
        assert_eq!(
            refused(LearningRate::Warmup { steps: 0 }),
            "the warm-up's `steps` is 0; it must be at least 1"
        );
        assert!(
            LearningRate::Cosine { steps: 1, min: 0.0 }
                .check(0.1)
                .is_ok()
        );
    }
}
