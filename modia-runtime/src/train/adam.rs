//! Adam (Kingma & Ba, 2015), with bias-corrected first and second moments,
//! a learning-rate [`LearningRate`] and optional clipping of the gradient's
//! norm.

use super::optimizer::{check_finite, check_lengths, norm2};
use super::state::StateReader;
use super::{Evaluate, LearningRate, Optimizer, OptimizerError, StepError, StepOutcome};
use crate::error::num;
use serde_json::json;

/// [`Optimizer::name`] of Adam.
const NAME: &str = "Adam";

/// The Adam optimiser's settings and state.
///
/// ```
/// use modia_runtime::train::{Adam, LearningRate};
///
/// // f = (x − 3)²: the gradient 2 (x − 3), its norm clipped to 1.
/// let mut adam = Adam::new(0.1)
///     .schedule(LearningRate::Exponential { decay: 0.995 })
///     .clip_norm(1.0);
/// let mut x = [0.0];
/// for _ in 0..2000 {
///     let g = [2.0 * (x[0] - 3.0)];
///     adam.update(&mut x, &g)?;
/// }
/// assert!((x[0] - 3.0).abs() < 1e-3);
/// # Ok::<(), modia_runtime::train::OptimizerError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Base step size α (the schedule's `base`).
    pub learning_rate: f64,
    /// Decay of the first moment, β₁.
    pub beta1: f64,
    /// Decay of the second moment, β₂.
    pub beta2: f64,
    /// Guard against division by zero, ε.
    pub epsilon: f64,
    /// How the step size changes over the steps.
    pub schedule: LearningRate,
    /// Largest 2-norm of the gradient: a longer gradient is scaled down to
    /// it before it enters the moments (`None`: no clipping).
    pub clip_norm: Option<f64>,
    first: Vec<f64>,
    second: Vec<f64>,
    steps: usize,
}

impl Adam {
    /// Adam with step size `learning_rate` and the usual β₁ = 0.9,
    /// β₂ = 0.999, ε = 1e-8 (Flux's and PyTorch's defaults), a constant
    /// rate and no clipping.
    pub fn new(learning_rate: f64) -> Adam {
        Adam {
            learning_rate,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            schedule: LearningRate::Constant,
            clip_norm: None,
            first: Vec::new(),
            second: Vec::new(),
            steps: 0,
        }
    }

    /// The same with the learning-rate schedule `schedule`.
    pub fn schedule(mut self, schedule: LearningRate) -> Adam {
        self.schedule = schedule;
        self
    }

    /// The same with gradients clipped to the 2-norm `max`.
    pub fn clip_norm(mut self, max: f64) -> Adam {
        self.clip_norm = Some(max);
        self
    }

    /// The number of steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The step size of the next step: the schedule's rate after
    /// [`Adam::steps`] steps.
    pub fn rate(&self) -> f64 {
        self.schedule.rate(self.learning_rate, self.steps)
    }

    /// One step: `x ← x − α_k·m̂/(√v̂ + ε)` with the moments of `gradient`
    /// (clipped to [`Adam::clip_norm`]) and α_k = [`Adam::rate`]. Adam
    /// needs no objective value: this is [`Optimizer::step`] without it.
    ///
    /// Refuses (and changes nothing) if a setting is out of range, if `x`
    /// and `gradient` differ in length or from the length of earlier steps,
    /// or if an entry of either is not finite.
    pub fn update(&mut self, x: &mut [f64], gradient: &[f64]) -> Result<(), OptimizerError> {
        self.check_settings()?;
        let step = self.steps + 1;
        let expected = if self.steps == 0 {
            x.len()
        } else {
            self.first.len()
        };
        check_lengths(NAME, step, expected, x, gradient)?;
        check_finite(NAME, step, "gradient entry", gradient)?;
        check_finite(NAME, step, "parameter", x)?;
        let rate = self.rate();
        let scale = match self.clip_norm {
            Some(max) if norm2(gradient) > max => max / norm2(gradient),
            _ => 1.0,
        };
        if self.steps == 0 {
            self.first = vec![0.0; x.len()];
            self.second = vec![0.0; x.len()];
        }
        self.steps = step;
        let power = i32::try_from(step).unwrap_or(i32::MAX);
        let (b1, b2) = (self.beta1, self.beta2);
        let (c1, c2) = (1.0 - b1.powi(power), 1.0 - b2.powi(power));
        for (((xi, &g), m), v) in x
            .iter_mut()
            .zip(gradient)
            .zip(&mut self.first)
            .zip(&mut self.second)
        {
            let g = g * scale;
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *xi -= rate * (*m / c1) / ((*v / c2).sqrt() + self.epsilon);
        }
        Ok(())
    }
}

impl Optimizer for Adam {
    fn name(&self) -> &'static str {
        NAME
    }

    /// A positive, finite learning rate and ε, β₁ and β₂ in `[0, 1)`, a
    /// positive, finite clipping norm and a schedule in range
    /// ([`LearningRate::check`]).
    fn check_settings(&self) -> Result<(), OptimizerError> {
        let refuse = |message| {
            Err(OptimizerError::Settings {
                optimizer: NAME,
                message,
            })
        };
        let mut positive = vec![
            ("learning rate", self.learning_rate),
            ("epsilon", self.epsilon),
        ];
        positive.extend(self.clip_norm.map(|c| ("clipping norm", c)));
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return refuse(format!(
                    "the {name} is {}; it must be positive and finite",
                    num(v)
                ));
            }
        }
        for (name, v) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&v) {
                return refuse(format!("{name} is {}; it must be in [0, 1)", num(v)));
            }
        }
        self.schedule.check(self.learning_rate).or_else(refuse)
    }

    /// [`Adam::update`]; Adam uses neither `value` nor `evaluate`, and
    /// always reports [`StepOutcome::Moved`].
    fn step<E>(
        &mut self,
        x: &mut [f64],
        _value: f64,
        gradient: &[f64],
        _evaluate: &mut Evaluate<'_, E>,
    ) -> Result<StepOutcome, StepError<E>> {
        self.update(x, gradient)
            .map(|()| StepOutcome::Moved)
            .map_err(StepError::Optimizer)
    }

    /// `{"optimizer": "Adam", "steps", "parameters", "first", "second"}`:
    /// the step count and the (biased) moments, exact in JSON.
    fn state(&self) -> serde_json::Value {
        json!({
            "optimizer": NAME,
            "steps": self.steps,
            "parameters": self.first.len(),
            "first": self.first,
            "second": self.second,
        })
    }

    fn restore(&mut self, state: &serde_json::Value) -> Result<(), OptimizerError> {
        let reader = StateReader::new(NAME, state)?;
        let steps = reader.count("steps")?;
        let n = reader.count("parameters")?;
        if steps == 0 && n != 0 {
            return Err(reader.error(format!("it has moments of {n} parameters but no steps")));
        }
        let first = reader.vector("first", n)?;
        let second = reader.vector("second", n)?;
        if let Some(i) = second.iter().position(|&v| v < 0.0) {
            return Err(reader.error(format!(
                "\"second\" entry {i} is {}; second moments are not negative",
                num(second[i])
            )));
        }
        (self.steps, self.first, self.second) = (steps, first, second);
        Ok(())
    }
}
#[cfg(test)]
mod tests {
    use super::super::test_problems::{assert_resumes_bit_identically, bits, rosenbrock, run};
    use super::*;
    use std::convert::Infallible;

    #[test]
    fn the_first_step_moves_each_parameter_by_the_learning_rate() {
        // m̂ = g and v̂ = g² after one step: Δx = −α·g/(|g| + ε).
        let mut adam = Adam::new(0.1);
        let mut x = [1.0, -2.0, 3.0];
        adam.update(&mut x, &[4.0, -0.5, 0.0]).unwrap();
        assert!((x[0] - (1.0 - 0.1 * 4.0 / (4.0 + 1e-8))).abs() < 1e-15);
        assert!((x[1] - (-2.0 + 0.1 * 0.5 / (0.5 + 1e-8))).abs() < 1e-15);
        assert_eq!(x[2], 3.0);
        assert_eq!(adam.steps(), 1);
    }

    #[test]
    fn the_second_step_follows_the_bias_corrected_moments() {
        let mut adam = Adam::new(0.01);
        let mut x = [0.0];
        adam.update(&mut x, &[1.0]).unwrap();
        adam.update(&mut x, &[3.0]).unwrap();
        let m = (0.9 * 0.1 * 1.0 + 0.1 * 3.0) / (1.0 - 0.81);
        let v = (0.999 * 0.001 * 1.0 + 0.001 * 9.0) / (1.0 - 0.999f64.powi(2));
        let expected = -0.01 / (1.0 + 1e-8) - 0.01 * m / (v.sqrt() + 1e-8);
        assert!((x[0] - expected).abs() < 1e-15, "{} vs {expected}", x[0]);
    }

    #[test]
    fn minimises_an_ill_conditioned_quadratic() {
        // f = (x0 − 1)² + 100 (x1 + 2)².
        let mut adam = Adam::new(0.05);
        let mut x = [5.0, 5.0];
        for _ in 0..3000 {
            let g = [2.0 * (x[0] - 1.0), 200.0 * (x[1] + 2.0)];
            adam.update(&mut x, &g).unwrap();
        }
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] + 2.0).abs() < 1e-3,
            "{x:?}"
        );
    }

    /// The moves of `steps` steps on the gradient 1 (m̂ = 1 and v̂ = 1 at
    /// every step, so step k moves by α_k / (1 + ε)), times 1 + ε.
    fn rates(adam: Adam, steps: usize) -> Vec<f64> {
        let mut adam = adam;
        let mut x = [0.0];
        (0..steps)
            .map(|_| {
                let before = x[0];
                adam.update(&mut x, &[1.0]).unwrap();
                (before - x[0]) * (1.0 + 1e-8)
            })
            .collect()
    }

    fn assert_rates(adam: Adam, expected: impl Fn(usize) -> f64) {
        for (k, rate) in rates(adam, 12).into_iter().enumerate() {
            let want = expected(k + 1);
            assert!(
                (rate - want).abs() <= 1e-9 * want,
                "step {}: {rate} vs {want}",
                k + 1
            );
        }
    }

    #[test]
    fn schedules_set_the_step_size_of_each_step() {
        let step = LearningRate::Step {
            every: 4,
            factor: 0.1,
        };
        assert_rates(Adam::new(0.5).schedule(step), |k| {
            0.5 * [1.0, 0.1, 0.01][(k - 1) / 4]
        });
        let exponential = LearningRate::Exponential { decay: 0.8 };
        assert_rates(Adam::new(0.2).schedule(exponential), |k| {
            0.2 * 0.8f64.powi(k as i32 - 1)
        });
        let cosine = LearningRate::Cosine {
            steps: 10,
            min: 0.001,
        };
        assert_rates(Adam::new(0.1).schedule(cosine), |k| {
            let t = ((k - 1) as f64 / 10.0).min(1.0);
            0.001 + 0.099 * (1.0 + (std::f64::consts::PI * t).cos()) / 2.0
        });
        assert_rates(Adam::new(0.3), |_| 0.3);
        let mut adam = Adam::new(0.1).schedule(LearningRate::Exponential { decay: 0.5 });
        adam.update(&mut [0.0], &[1.0]).unwrap();
        assert_eq!(adam.rate(), 0.05);
    }

    #[test]
    fn a_long_gradient_is_clipped_to_the_norm() {
        // |(6, 8)| = 10, clipped to 1: (0.6, 0.8).
        let mut clipped = Adam::new(0.1).clip_norm(1.0);
        let mut unit = Adam::new(0.1);
        let (mut x, mut y) = ([1.0, 2.0], [1.0, 2.0]);
        clipped.update(&mut x, &[6.0, 8.0]).unwrap();
        unit.update(&mut y, &[0.6, 0.8]).unwrap();
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-15, "{x:?} vs {y:?}");
        }
        // Not the unclipped step: 0.1·6/(6 + ε) differs from 0.1·0.6/(0.6 + ε).
        let mut z = [1.0, 2.0];
        Adam::new(0.1).update(&mut z, &[6.0, 8.0]).unwrap();
        assert!((z[0] - x[0]).abs() > 1e-10);
        // The moments hold the clipped gradient: the second step matches too.
        clipped.update(&mut x, &[-3.0, 0.0]).unwrap();
        unit.update(&mut y, &[-1.0, 0.0]).unwrap();
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-15, "{x:?} vs {y:?}");
        }
        // A gradient within the norm is used as it is.
        let (mut p, mut q) = ([1.0, 2.0], [1.0, 2.0]);
        Adam::new(0.1)
            .clip_norm(10.0)
            .update(&mut p, &[6.0, 8.0])
            .unwrap();
        Adam::new(0.1).update(&mut q, &[6.0, 8.0]).unwrap();
        assert_eq!(bits(&p), bits(&q));
    }

    #[test]
    fn a_restored_state_continues_bit_identically() {
        assert_resumes_bit_identically(
            || {
                Adam::new(0.01)
                    .schedule(LearningRate::Exponential { decay: 0.99 })
                    .clip_norm(50.0)
            },
            rosenbrock,
            &[-1.2, 1.0],
        );
    }

    #[test]
    fn a_state_that_does_not_fit_is_refused_and_changes_nothing() {
        let mut adam = Adam::new(0.01);
        let mut x = [-1.2, 1.0];
        run(&mut adam, &mut x, rosenbrock, 3);
        let before = adam.clone();
        let refused = |adam: &mut Adam, state: serde_json::Value| {
            adam.restore(&state).unwrap_err().to_string()
        };
        assert_eq!(
            refused(&mut adam, crate::train::Lbfgs::new().state()),
            "cannot restore the Adam state: it is a state of L-BFGS, not of Adam"
        );
        let mut state = adam.state();
        state["first"] = serde_json::json!([0.1, 0.2, 0.3]);
        assert_eq!(
            refused(&mut adam, state.clone()),
            "cannot restore the Adam state: \"first\" has 3 entries for 2 parameters"
        );
        state["first"] = serde_json::json!([0.1, 0.2]);
        state["second"] = serde_json::json!([0.1, -0.2]);
        assert_eq!(
            refused(&mut adam, state.clone()),
            "cannot restore the Adam state: \"second\" entry 1 is -0.2; second moments are not negative"
        );
        state["steps"] = serde_json::json!(0);
        assert_eq!(
            refused(&mut adam, state),
            "cannot restore the Adam state: it has moments of 2 parameters but no steps"
        );
        assert_eq!(adam, before);
        // The restored state fixes the number of parameters.
        let mut other = Adam::new(0.01);
        other.restore(&adam.state()).unwrap();
        let err = other
            .update(&mut [1.0, 2.0, 3.0], &[1.0, 1.0, 1.0])
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "Adam step 4: 3 parameters, but the earlier steps had 2"
        );
    }

    #[test]
    fn refused_steps_name_the_entry_or_setting_and_change_nothing() {
        let mut adam = Adam::new(0.1);
        let mut x = [1.0, 2.0];
        adam.update(&mut x, &[0.5, -0.5]).unwrap();
        let (before, state) = (x, adam.state());
        let mut nothing = |_: &[f64]| -> Result<(f64, Vec<f64>), Infallible> { unreachable!() };
        let err = adam
            .step(&mut x, 1.0, &[0.5, f64::NAN], &mut nothing)
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "Adam step 2: gradient entry 1 is NaN; the parameters were not changed"
        );
        let err = adam
            .update(&mut [f64::NEG_INFINITY, 1.0], &[0.5, 0.5])
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "Adam step 2: parameter 0 is -inf; the parameters were not changed"
        );
        let err = adam.update(&mut x, &[0.5]).unwrap_err();
        assert_eq!(
            err,
            OptimizerError::Lengths {
                optimizer: "Adam",
                step: 2,
                expected: 2,
                parameters: 2,
                gradient: 1
            }
        );
        assert_eq!(
            err.to_string(),
            "Adam step 2: 1 gradient entries for 2 parameters"
        );
        assert_eq!((x, adam.state()), (before, state));
        let settings = |adam: Adam| adam.check_settings().unwrap_err().to_string();
        assert_eq!(
            settings(Adam::new(f64::NAN)),
            "Adam: the learning rate is NaN; it must be positive and finite"
        );
        let mut adam = Adam::new(0.1);
        adam.beta2 = 1.0;
        assert_eq!(settings(adam), "Adam: beta2 is 1; it must be in [0, 1)");
        assert_eq!(
            settings(Adam::new(0.1).clip_norm(0.0)),
            "Adam: the clipping norm is 0; it must be positive and finite"
        );
        assert_eq!(
            settings(Adam::new(0.1).schedule(LearningRate::Cosine { steps: 5, min: 0.5 })),
            "Adam: the cosine schedule's minimum is 0.5; it must be in [0, 0.1] (the learning rate)"
        );
        let err = Adam::new(0.0).update(&mut x, &[1.0, 1.0]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "Adam: the learning rate is 0; it must be positive and finite"
        );
        assert_eq!(x, before);
    }
}
