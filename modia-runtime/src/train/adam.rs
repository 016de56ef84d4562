//! Adam (Kingma & Ba, 2015), with bias-corrected first and second moments.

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

    /// One step: `x ← x − α·m̂/(√v̂ + ε)` with the moments of `gradient`.
    ///
    /// # Panics
    ///
    /// If `x` and `gradient` differ in length, or differ from the lengths of
    /// earlier steps.
    pub fn step(&mut self, x: &mut [f64], gradient: &[f64]) {
        assert_eq!(x.len(), gradient.len(), "one gradient entry per parameter");
        if self.steps == 0 {
            self.first = vec![0.0; x.len()];
            self.second = vec![0.0; x.len()];
        }
        assert_eq!(self.first.len(), x.len(), "Adam keeps its parameter count");
        self.steps += 1;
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
        adam.step(&mut x, &[4.0, -0.5, 0.0]);
        assert!((x[0] - (1.0 - 0.1 * 4.0 / (4.0 + 1e-8))).abs() < 1e-15);
        assert!((x[1] - (-2.0 + 0.1 * 0.5 / (0.5 + 1e-8))).abs() < 1e-15);
        assert_eq!(x[2], 3.0);
        assert_eq!(adam.steps(), 1);
    }

    #[test]
    fn the_second_step_follows_the_bias_corrected_moments() {
        let mut adam = Adam::new(0.01);
        let mut x = [0.0];
        adam.step(&mut x, &[1.0]);
        adam.step(&mut x, &[3.0]);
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
            adam.step(&mut x, &g);
        }
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] + 2.0).abs() < 1e-3,
            "{x:?}"
        );
    }
}
