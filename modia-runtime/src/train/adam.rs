//! Adam (Kingma & Ba, 2015), with bias-corrected first and second moments.

use std::fmt;

/// Why [`Adam::step`] refused a step; the parameters and the moments are
/// left as they were.
#[derive(Debug, Clone, PartialEq)]
pub enum AdamError {
    /// A setting is out of its range ([`Adam::check_settings`] says which).
    Settings {
        /// The step that was refused (1 for the first).
        step: i32,
        /// Which setting, its value and its range.
        message: String,
    },
    /// The gradient and the parameters differ in length, or differ from the
    /// length of earlier steps.
    Lengths {
        /// The step that was refused.
        step: i32,
        /// Number of parameters (of the earlier steps, if any).
        parameters: usize,
        /// Number of gradient entries given.
        gradient: usize,
    },
    /// A gradient entry or a parameter is NaN or infinite.
    NonFinite {
        /// The step that was refused.
        step: i32,
        /// `"gradient entry"` or `"parameter"`.
        what: &'static str,
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
}

impl fmt::Display for AdamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AdamError::Settings { step, message } => write!(f, "Adam step {step}: {message}"),
            AdamError::Lengths {
                step,
                parameters,
                gradient,
            } => write!(
                f,
                "Adam step {step}: {gradient} gradient entries for {parameters} parameters"
            ),
            AdamError::NonFinite {
                step,
                what,
                index,
                value,
            } => write!(
                f,
                "Adam step {step}: {what} {index} is {value}; the weights were not changed"
            ),
        }
    }
}

impl std::error::Error for AdamError {}

/// The Adam optimiser's settings and state.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Step size α.
    pub learning_rate: f64,
    /// Decay of the first moment, β₁.
    pub beta1: f64,
    /// Decay of the second moment, β₂.
    pub beta2: f64,
    /// Guard against division by zero, ε.
    pub epsilon: f64,
    first: Vec<f64>,
    second: Vec<f64>,
    steps: i32,
}

impl Adam {
    /// Adam with step size `learning_rate` and the usual β₁ = 0.9,
    /// β₂ = 0.999, ε = 1e-8 (Flux's and PyTorch's defaults).
    pub fn new(learning_rate: f64) -> Adam {
        Adam {
            learning_rate,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            first: Vec::new(),
            second: Vec::new(),
            steps: 0,
        }
    }

    /// The number of steps taken.
    pub fn steps(&self) -> i32 {
        self.steps
    }

    /// Checks the settings: a positive, finite learning rate and ε, and
    /// β₁, β₂ in `[0, 1)`; the message names the setting and its value.
    pub fn check_settings(&self) -> Result<(), String> {
        let positive = [
            ("learning rate", self.learning_rate),
            ("epsilon", self.epsilon),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("the {name} is {v}; it must be positive and finite"));
            }
        }
        for (name, v) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&v) {
                return Err(format!("{name} is {v}; it must be in [0, 1)"));
            }
        }
        Ok(())
    }

    /// One step: `x ← x − α·m̂/(√v̂ + ε)` with the moments of `gradient`.
    ///
    /// Refuses (and changes nothing) if a setting is out of range, if `x`
    /// and `gradient` differ in length or from the length of earlier steps,
    /// or if an entry of either is not finite.
    pub fn step(&mut self, x: &mut [f64], gradient: &[f64]) -> Result<(), AdamError> {
        let step = self.steps + 1;
        self.check_settings()
            .map_err(|message| AdamError::Settings { step, message })?;
        let parameters = if self.steps == 0 {
            x.len()
        } else {
            self.first.len()
        };
        if x.len() != parameters || gradient.len() != parameters {
            return Err(AdamError::Lengths {
                step,
                parameters,
                gradient: gradient.len(),
            });
        }
        for (what, values) in [("gradient entry", gradient), ("parameter", &*x)] {
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(AdamError::NonFinite {
                    step,
                    what,
                    index,
                    value: values[index],
                });
            }
        }
        if self.steps == 0 {
            self.first = vec![0.0; x.len()];
            self.second = vec![0.0; x.len()];
        }
        self.steps = step;
        let (b1, b2) = (self.beta1, self.beta2);
        let (c1, c2) = (1.0 - b1.powi(self.steps), 1.0 - b2.powi(self.steps));
        for (((xi, &g), m), v) in x
            .iter_mut()
            .zip(gradient)
            .zip(&mut self.first)
            .zip(&mut self.second)
        {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *xi -= self.learning_rate * (*m / c1) / ((*v / c2).sqrt() + self.epsilon);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_step_moves_each_parameter_by_the_learning_rate() {
        // m̂ = g and v̂ = g² after one step: Δx = −α·g/(|g| + ε).
        let mut adam = Adam::new(0.1);
        let mut x = [1.0, -2.0, 3.0];
        adam.step(&mut x, &[4.0, -0.5, 0.0]).unwrap();
        assert!((x[0] - (1.0 - 0.1 * 4.0 / (4.0 + 1e-8))).abs() < 1e-15);
        assert!((x[1] - (-2.0 + 0.1 * 0.5 / (0.5 + 1e-8))).abs() < 1e-15);
        assert_eq!(x[2], 3.0);
        assert_eq!(adam.steps(), 1);
    }

    #[test]
    fn the_second_step_follows_the_bias_corrected_moments() {
        let mut adam = Adam::new(0.01);
        let mut x = [0.0];
        adam.step(&mut x, &[1.0]).unwrap();
        adam.step(&mut x, &[3.0]).unwrap();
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
            adam.step(&mut x, &g).unwrap();
        }
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] + 2.0).abs() < 1e-3,
            "{x:?}"
        );
    }
}
