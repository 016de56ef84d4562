//! Training parameters (typically the weights of ANN slots) on
//! trajectories: the Adam optimiser and the growing-horizon scheme of the
//! grey-box paper, with gradients by forward mode
//! ([`crate::sensitivity::gradient`]) or by the adjoint
//! ([`crate::sensitivity::adjoint`]).
//!
//! A growing horizon fits the first few checkpoints of a trajectory, then
//! adds one checkpoint at a time, each stage starting from the parameters
//! the last one reached, so that the optimiser never faces the whole,
//! badly conditioned long-horizon loss from a random start.
//!
//! ```
//! use modia_runtime::ann::{Activation, Mlp};
//! use modia_runtime::sensitivity::gradient::{CheckpointMse, Wrt};
//! use modia_runtime::train::{Adam, Gradients, GrowingHorizon, Setup, train};
//! use modia_runtime::{Options, Simulation, model};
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
//! let data = CheckpointMse::new(times, vec![0], targets)?;
//!
//! let net = Mlp::new(&[1, 8, 1], &[Activation::Tanh, Activation::Identity])?.with_seed(1);
//! let sim = Simulation::with_slots(Decay, (net,))?;
//! let mut p = sim.parameters();
//! let opts = Options::default().rtol(1e-8);
//! let setup = Setup {
//!     model: &Decay, slots: sim.slots(), init: &[None], t0: 0.0, options: &opts,
//!     gradients: Gradients::Adjoint,
//! };
//! let horizon = GrowingHorizon { data, initial: 2, threshold: 0.01, max_stage_iterations: 2000 };
//! let wrt = Wrt::param_range(sim.slot_weights("rate")?);
//! # use std::ops::ControlFlow;
//! let training = train(&setup, &mut p, &wrt, &horizon, &mut Adam::new(0.02), |_| ControlFlow::Continue(()))?;
//! assert!(training.finished && training.last.d_max < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adam;
mod horizon;

pub use adam::{Adam, AdamError};
pub use horizon::{
    Gradients, GrowingHorizon, Iteration, Setup, Stage, TrainError, Training, train,
};
