//! ODE solvers, generic over the [`crate::Scalar`].
//!
//! One module per job: [`tsit5`], [`rk4`] and the stiff solver
//! [`rosenbrock`] (tableau, step, interpolant; [`lu`] for its linear systems),
//! [`controller`] (PI step-size control), [`norm`] (the error norm with
//! partials), [`initial_step`] (Hairer's first-step guess), [`integrate`]
//! (the loop: stops, saving, statistics), [`record`] and [`dense`] (what is
//! kept), [`rhs`] (the counted, checked right-hand side) and [`method`] (the
//! trait a method implements for the loop).

pub mod controller;
pub mod dense;
pub mod initial_step;
pub mod integrate;
pub mod lu;
pub mod method;
pub mod norm;
pub mod record;
pub mod rhs;
pub mod rk4;
pub mod rosenbrock;
pub mod tsit5;

pub use integrate::solve;
