//! Training on a modeler's own data: physical parameters and the weights
//! of ANN slots fitted to measured experiments.
//!
//! * [`Dataset`]: experiments, each with its own parameter overrides,
//!   initial values, sample times and measured variables (any variable of
//!   the model by name; missing samples are skipped), built in code or read
//!   from CSV files and a JSON manifest, with errors that name file, line
//!   and column.
//! * [`Trainer`]: the loss over every experiment ([`Fit`]: the paper's MSE
//!   or one normalised per variable, an L2 regulariser on the weights),
//!   gradients of all experiments in parallel on rayon's pool by a
//!   [`crate::SensitivityProblem`] each, on the whole horizon or the
//!   paper's growing one ([`Schedule`]), with single or multiple shooting
//!   ([`Shooting`]), stepped by an [`Optimizer`] ([`Adam`] with schedules
//!   and clipping, [`Lbfgs`] through `argmin`, or the user's own) in
//!   bounded variables ([`Bounds`]).
//! * Runs that survive interruption: the whole state is written
//!   atomically to a checkpoint after every stage and every few steps,
//!   and on SIGINT or SIGTERM ([`Interrupt`]); a resumed run ends exactly
//!   where an uninterrupted one does. A [`TrainingRecord`] keeps the
//!   settings, the stages and their wall times, and the trained values.
//! * [`fit_prescaler`]: an input map for a [`crate::ann::Prescaled`]
//!   network, fitted to the range of its inputs along the experiments.
//!
//! Estimating the time constant of a first-order lag from a CSV file:
//!
//! ```
//! use modia_runtime::train::{Dataset, Experiment, Lbfgs, Schedule, Settings, Trainer};
//! use modia_runtime::{Options, Simulation, Wrt, model};
//!
//! model! {
//!     model Lag {
//!         param T = 0.5, k = 2.0;
//!         var y(init = 0.0);
//!         equations { T * der(y) = k - y; }
//!     }
//! }
//!
//! // Measurements y(t) = 2 (1 − exp(−t/0.8)), written as a user would have them.
//! let dir = std::env::temp_dir().join(format!("modia-train-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let mut csv = String::from("time,y\n");
//! for k in 1..=20 {
//!     let t = 0.25 * k as f64;
//!     csv += &format!("{t},{}\n", 2.0 * (1.0 - (-t / 0.8).exp()));
//! }
//! std::fs::write(dir.join("step.csv"), csv)?;
//!
//! let data = Dataset::new(vec![Experiment::read_csv("step", &dir.join("step.csv"))?])?;
//! let mut sim = Simulation::new(Lag);
//! let opts = Options::default().rtol(1e-10).atol(1e-12);
//! let settings = Settings {
//!     schedule: Schedule::Whole { iterations: 100, tolerance: 1e-10 },
//!     ..Settings::default()
//! };
//! let wrt = Wrt::params(&["T"]);
//! let training = Trainer::new(&mut sim, &data, &wrt, &opts, Lbfgs::new())
//!     .settings(settings)
//!     .run()?;
//! assert!(training.finished);
//! assert!((sim.parameters()[0] - 0.8).abs() < 1e-6);
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adam;
mod bounds;
mod checkpoint;
mod csv;
mod dataset;
mod interrupt;
mod lbfgs;
mod objective;
mod optimizer;
mod prescaler;
mod progress;
mod record;
mod schedule;
mod segments;
mod state;
#[cfg(test)]
mod test_problems;
mod trainer;

pub use adam::Adam;
pub use bounds::{Bound, Bounds};
pub use dataset::{Dataset, DatasetError, Experiment, Location};
pub use interrupt::{Interrupt, Interrupted};
pub use lbfgs::Lbfgs;
pub use objective::{Evaluation, Fit, Shooting};
pub use optimizer::{Evaluate, Optimizer, OptimizerError, StepError, StepOutcome};
pub use prescaler::fit_prescaler;
pub use progress::Progress;
pub use record::{StageRecord, TrainingRecord};
pub use schedule::LearningRate;
pub use trainer::{Iteration, Schedule, Settings, TrainError, Trainer, Training};
