//! ODE solvers, generic over the [`crate::Scalar`].
//!
//! One module per job: the explicit Runge–Kutta step over a tableau
//! ([`explicit`]) with the tableaux of Tsit5 ([`tsit5`]) and RK4 ([`rk4`]),
//! the stiff solver [`rosenbrock`] (tableau, step, interpolant, reverse
//! step), [`controller`] (PI step-size control), [`norm`] (the error norm
//! with partials), [`initial_step`] (Hairer's first-step guess), [`plan`]
//! (the options resolved for one span), [`integrate`] (the loop: stops,
//! saving, statistics), [`record`] (what is kept), [`rhs`] (the counted,
//! checked right-hand side), [`method`] (the trait a method implements for
//! the loop) and [`reverse`] (the taped solve and the backward sweep of the
//! discrete adjoint). Everything but [`solve`] is internal to the crate.

pub(crate) mod controller;
pub(crate) mod explicit;
pub(crate) mod hybrid;
pub(crate) mod initial_step;
pub(crate) mod integrate;
pub(crate) mod method;
pub(crate) mod norm;
pub(crate) mod plan;
pub(crate) mod record;
pub(crate) mod reverse;
pub(crate) mod rhs;
pub(crate) mod rk4;
pub(crate) mod rosenbrock;
pub(crate) mod tsit5;

pub use integrate::solve;
