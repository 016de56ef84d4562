//! What an explicit one-step method provides to the integrator loop.
//!
//! The loop ([`super::solve`]) owns time, step sizes, stops and saving; a
//! method owns its stage buffers (allocated once per solve), takes one step
//! and interpolates inside it. Tsit5, RK4 and the linearly implicit Rodas4
//! implement it; the last one uses the hooks with defaults below
//! ([`Method::prepare`], [`Method::EMBEDDED_ORDER`], [`Method::linear_algebra_stats`]).

use super::reverse::ReverseStep;
use super::rhs::{Failure, Rhs};
use crate::dense::DenseKind;
use crate::{Model, Scalar, Slots};

/// The times of one accepted step, as the loop took it: what a reverse
/// step needs besides the method's tape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepTimes {
    /// Start of the step.
    pub t: f64,
    /// Its size, `t_new − t`.
    pub h: f64,
    /// The new time (a stop exactly, when the step lands on one).
    pub t_new: f64,
    /// Time of the stages at the step's end (just below a stop it lands on).
    pub t_end: f64,
    /// Time of the first derivative (just above a stop the step starts on).
    pub t_first: f64,
}

/// One one-step method (explicit Runge–Kutta or Rosenbrock) with dense output.
pub(crate) trait Method<T: Scalar> {
    /// How [`Method::push_segment`] lays out a step, for the stored dense output.
    const DENSE: DenseKind;

    /// The reverse step of the method (in `f64`, from [`Method::record`]'s tape).
    type Reverse: ReverseStep;

    /// Order of the embedded solution of the error estimate (its local
    /// error is `O(h^(EMBEDDED_ORDER + 1))`): sets the exponents of the PI
    /// controller and of the first-step guess. 4 for Tsit5.
    const EMBEDDED_ORDER: u32 = 4;

    /// A method with its buffers for `n` states.
    fn with_states(n: usize) -> Self;

    /// The buffer for `f(t, y)` at the start of the next step; the loop fills
    /// it at the start and after every stop, [`Method::reuse_last`] otherwise.
    fn first_derivative_mut(&mut self) -> &mut [T];

    /// Takes one step of size `h` from `(t, y)` into `y_new`, given
    /// [`Method::first_derivative_mut`] holds `f(t, y)`.
    ///
    /// Stages at the end of the step (`c = 1`) are evaluated at time `t_end`:
    /// `t + h`, or just below it when the step lands on a stop, so that a
    /// right-hand side that jumps there is seen from the left. With `err`,
    /// writes the local error estimate `y_new − ŷ` of the embedded pair.
    #[allow(clippy::too_many_arguments)]
    fn step<M: Model, S: Slots>(
        &mut self,
        rhs: &mut Rhs<'_, M, S, T>,
        t: f64,
        h: f64,
        t_end: f64,
        y: &[T],
        y_new: &mut [T],
        err: Option<&mut [T]>,
    ) -> Result<(), Failure>;

    /// Called once for every new step start `(t, y)` (at `t0`, after every
    /// accepted step; not again when a step is retried after a rejection),
    /// after the loop has filled [`Method::first_derivative_mut`] or called
    /// [`Method::reuse_last`]. `t` is the time the loop uses for the first
    /// derivative (just above a stop after landing on one).
    ///
    /// An implicit method evaluates its Jacobian here. Nothing by default.
    fn prepare<M: Model, S: Slots>(
        &mut self,
        _model: &M,
        _slots: &S,
        _rhs: &mut Rhs<'_, M, S, T>,
        _t: f64,
        _y: &[T],
    ) -> Result<(), Failure> {
        Ok(())
    }

    /// Jacobian evaluations and LU factorisations so far (none for an
    /// explicit method).
    fn linear_algebra_stats(&self) -> (usize, usize) {
        (0, 0)
    }

    /// Whether the step just taken (of size `h`, ending at `y_new`) was
    /// limited by the method's stability rather than by its accuracy
    /// (Hairer & Wanner II, IV.2, "stiffness detection"): an explicit
    /// method estimates `h·|λ|` of the dominant eigenvalue from two stages
    /// at the same time and compares it with its stability boundary. The
    /// loop counts such steps to tell a stiff problem that ran out of steps.
    /// `false` by default (an L-stable method is never limited so).
    fn stability_limited(&self, _h: f64, _y_new: &[T]) -> bool {
        false
    }

    /// After an accepted step that did not end on a stop: the derivative at
    /// the end of the step becomes the first one of the next (FSAL).
    fn reuse_last(&mut self);

    /// The solution at `t + θ·h` inside the last step (from `y0` to `y1`).
    fn interpolate(&self, theta: f64, h: f64, y0: &[T], y1: &[T], out: &mut [T]);

    /// Appends what the dense output needs of the last step to `data`
    /// (layout given by [`Method::DENSE`]).
    fn push_segment(&self, y0: &[T], y1: &[T], data: &mut Vec<T>);

    /// Entries [`Method::record`] appends per step for `n` states.
    fn tape_len(n: usize) -> usize;

    /// Appends the real parts of what the reverse step needs of the last
    /// step (from `y0`) to `tape`: its stages, and for an implicit method
    /// the factors of its linear systems.
    fn record(&self, y0: &[T], tape: &mut Vec<f64>);
}
