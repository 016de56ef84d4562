//! Training parameters (typically the weights of ANN slots) on
//! trajectories: the Adam optimiser and the growing-horizon scheme of the
//! grey-box paper, with gradients of a [`crate::SensitivityProblem`] by
//! forward mode or the adjoint ([`crate::Method`]).
//!
//! A growing horizon fits the first few checkpoints of a trajectory, then
//! adds one checkpoint at a time, each stage starting from the parameters
//! the last one reached, so that the optimiser never faces the whole,
//! badly conditioned long-horizon loss from a random start.
//!
//! ```
//! use modia_runtime::ann::{Activation, Mlp};
//! use modia_runtime::train::{Adam, GrowingHorizon, Setup, train};
//! use modia_runtime::{CheckpointMse, Method, Options, Simulation, Wrt, model};
//!
//! model! {
//!     model Decay {
//!         param k = 0.8;
//!         var x(init = 2.0), r;
//!         equations { der(x) = -r; #[replace_with_ann(rate, inputs = [x])] r = k * x; }
//!     }
//! }
//!
//! // Measurements of x: the physics' solution 2 exp(-0.8 t).
//! let times: Vec<f64> = (1..=8).map(|k| 0.25 * k as f64).collect();
//! let targets = times.iter().map(|t| vec![2.0 * (-0.8 * t).exp()]).collect();
//! let data = CheckpointMse::new(&["x"], times, targets)?;
//!
//! let net = Mlp::new(&[1, 8, 1], &[Activation::Tanh, Activation::Identity])?.with_seed(1);
//! let mut sim = Simulation::with_slots(Decay, (net,))?;
//! let opts = Options::default().rtol(1e-8);
//! let setup = Setup { t0: 0.0, options: &opts, method: Method::Adjoint };
//! let horizon = GrowingHorizon { data, initial: 2, threshold: 0.01, max_stage_iterations: 2000 };
//! let wrt = Wrt::param_range(sim.slot_weights("rate")?);
//! # use std::ops::ControlFlow;
//! let training = train(&mut sim, &setup, &wrt, &horizon, &mut Adam::new(0.02), |_| ControlFlow::Continue(()))?;
//! assert!(training.finished && training.last.d_max < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adam;
mod csv;
mod dataset;
mod horizon;

pub use adam::{Adam, AdamError};
pub use dataset::{Dataset, DatasetError, Experiment, Location};
pub use horizon::{GrowingHorizon, Iteration, Setup, Stage, TrainError, Training, train};
