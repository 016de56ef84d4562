//! The grey-box vehicle experiment of the paper (spec `vehicle-model.md`).
//!
//! * [`experiment`]: simulating the maneuvers and the spec's reference figures.
//! * [`grey_box`]: the paper's network in the normal-load slot.
//! * [`training`]: the paper's growing-horizon training of that network.
//! * [`study`]: the study beyond the paper: variants of the grey box, each
//!   trained the same way and validated on maneuvers it was not trained on.
//! * [`plots`]: the paper's figures (tracks, yaw angle, normal loads).
//! * [`functions`]: the elementary functions of the model (smooth pole, magic
//!   formula, zero-slip-safe friction and magnitude, normal loads), generic
//!   over the scalar so `model!` code can call them.
//! * [`maneuver`]: the maneuvers p1..p4 (and the study's p5, p6) and the
//!   double-lane-change steering.
//! * [`reference`](mod@reference): the hand-written `f64` right-hand side, the speed baseline.
//! * [`model`](mod@model): the reference model in the modeling language
//!   ([`VehiclePhysics`], tagged as the paper's grey box [`VehicleReference`]
//!   and as the invariant-preserving [`model::VehicleInvariant`]).
//! * [`hand_written`]: the same equations as a generic [`modia_runtime::Model`].

#![warn(missing_docs)]

pub mod components;
pub mod experiment;
pub mod functions;
pub mod grey_box;
pub mod hand_written;
pub mod maneuver;
pub mod model;
pub mod plots;
pub mod reference;
pub mod study;
pub mod training;

pub use hand_written::HandWrittenVehicle;
pub use maneuver::{Maneuver, steering};
pub use model::{VehiclePhysics, VehicleReference};
pub use reference::{RhsDetail, VehicleParams, reference_rhs, reference_rhs_detail};
