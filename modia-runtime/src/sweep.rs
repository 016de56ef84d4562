//! Parameter studies: the same simulation for each of several values of one
//! parameter or initial value, run in parallel.

use crate::{Model, Options, SimError, Simulation, Slots, Solution};
use rayon::prelude::*;

impl<M: Model, S: Slots> Simulation<M, S> {
    /// Simulates from `t0` to `t1` once per value in `values` of `name` (a
    /// parameter, or a state whose initial value is varied), everything
    /// else as set on this simulation; the runs go in parallel (rayon).
    ///
    /// The outer error is for what no run can get past: an unknown name
    /// (listing the valid ones) or a value that is not finite. Each run's
    /// own result follows, in the order of `values`, so that a run that
    /// fails (an error naming its time and cause) leaves the others.
    ///
    /// ```
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     model Decay { param k = 1.0; var x(init = 1.0); equations { der(x) = -k * x; } }
    /// }
    ///
    /// let sim = Simulation::new(Decay);
    /// let runs = sim.sweep("k", &[0.5, 1.0, 2.0], 0.0, 1.0, &Options::default())?;
    /// for (k, run) in [0.5, 1.0, 2.0].iter().zip(runs) {
    ///     let x1 = run?.at("x", 1.0)?;
    ///     assert!((x1 - (-k as f64).exp()).abs() < 1e-5);
    /// }
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub fn sweep(
        &self,
        name: &str,
        values: &[f64],
        t0: f64,
        t1: f64,
        opts: &Options,
    ) -> Result<Vec<Result<Solution, SimError>>, SimError>
    where
        M: Clone + Send + Sync + 'static,
        S: Clone + Send + Sync + 'static,
    {
        let is_state = M::STATES.contains(&name);
        let runs: Vec<Simulation<M, S>> = values
            .iter()
            .map(|&value| {
                let mut run = self.clone();
                if is_state {
                    run.set_init(name, value)?;
                } else {
                    run.set(name, value)
                        .map_err(|e| with_states::<M>(e, name))?;
                }
                Ok(run)
            })
            .collect::<Result<_, SimError>>()?;
        Ok(runs
            .par_iter()
            .map(|run| run.simulate(t0, t1, opts))
            .collect())
    }
}

/// An unknown name is neither a parameter nor a state: the error lists both.
fn with_states<M: Model>(e: SimError, name: &str) -> SimError {
    match e {
        SimError::UnknownName { .. } => SimError::UnknownName {
            kind: "parameter or state",
            name: name.to_string(),
            valid: M::PARAMETERS.iter().chain(M::STATES).copied().collect(),
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use crate::{Options, Simulation};

    crate::model! {
        /// `x' = sqrt(c − t)·x`: defined while `t < c`.
        model Root {
            param c = 2.0;
            var x(init = 1.0);
            equations { der(x) = sqrt(c - time) * x; }
        }
    }

    fn opts() -> Options {
        Options::default().rtol(1e-10).atol(1e-12)
    }

    /// `x(1) = exp(∫₀¹ sqrt(c − t) dt) = exp(2/3·(c^1.5 − (c − 1)^1.5))`,
    /// for each `c` and for each initial value, in the order given.
    #[test]
    fn each_run_is_its_closed_form_in_order() {
        let mut sim = Simulation::new(Root);
        let cs = [1.5, 2.0, 4.0];
        let runs = sim.sweep("c", &cs, 0.0, 1.0, &opts()).unwrap();
        for (c, run) in cs.iter().zip(runs) {
            let x1 = run.unwrap().at("x", 1.0).unwrap();
            let exact = (2.0 / 3.0 * (c.powf(1.5) - (c - 1.0).powf(1.5))).exp();
            assert!((x1 - exact).abs() < 1e-8 * exact, "c = {c}");
        }
        sim.set("c", 4.0).unwrap();
        let runs = sim.sweep("x", &[1.0, -3.0], 0.0, 1.0, &opts()).unwrap();
        let exact = (2.0 / 3.0 * (8.0 - 3f64.powf(1.5))).exp();
        for (x0, run) in [1.0, -3.0].iter().zip(runs) {
            let x1 = run.unwrap().at("x", 1.0).unwrap();
            assert!((x1 - x0 * exact).abs() < 1e-8 * exact, "x0 = {x0}");
        }
    }

    /// A run that fails leaves the others; bad names and values fail all.
    #[test]
    fn a_failing_run_is_its_own_error() {
        let sim = Simulation::new(Root);
        let runs = sim.sweep("c", &[2.0, 0.5, 3.0], 0.0, 1.0, &opts()).unwrap();
        assert!(runs[0].is_ok() && runs[2].is_ok());
        let err = runs[1].as_ref().unwrap_err().to_string();
        assert!(err.contains("not finite"), "{err}");
        let err = sim.sweep("d", &[1.0], 0.0, 1.0, &opts()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown parameter or state `d`; valid parameter or state names: c, x"
        );
        let err = sim.sweep("c", &[f64::NAN], 0.0, 1.0, &opts()).unwrap_err();
        assert_eq!(
            err.to_string(),
            "the parameter `c` is NaN; it must be finite"
        );
    }
}
