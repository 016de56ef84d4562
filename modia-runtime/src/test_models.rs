//! Hand-written models for the runtime's tests: each implements [`Model`]
//! directly, as generated code would, with a known solution.

use crate::{Model, ModelError, Scalar, Slots, Structure};

macro_rules! structure {
    ($name:ident, $($state:literal),*) => {
        static $name: Structure = Structure::states_only(&[$($state),*]);
    };
}

/// A small deterministic generator of uniform numbers in [0, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn resolve(defaults: &[f64], given: &[Option<f64>], p: &mut [f64]) {
    for i in 0..defaults.len() {
        p[i] = given.get(i).copied().flatten().unwrap_or(defaults[i]);
    }
}

/// `x' = p·x + 1`, `x(0) = 0`; `p` defaults to −1.
#[derive(Debug, Clone)]
pub struct Linear;
structure!(LINEAR, "x");

impl Model for Linear {
    const NAME: &'static str = "Linear";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &["p"];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = p * x + 1";
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        resolve(&[-1.0], given, p);
    }
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::zero();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        _t: T,
        x: &[T],
        p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = p[0] * x[0] + 1.0;
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn structure(&self) -> &'static Structure {
        &LINEAR
    }
}

/// Harmonic oscillator `x' = v, v' = −w2·x` with `w2` defaulting to `w²`
/// (a dependent default), `x(0) = 1, v(0) = 0`, and the algebraic variable
/// `E = (v² + w2·x²) / 2` (constant `w2 / 2`).
#[derive(Debug, Clone)]
pub struct Oscillator;
structure!(OSCILLATOR, "x", "v");

impl Model for Oscillator {
    const NAME: &'static str = "Oscillator";
    const STATES: &'static [&'static str] = &["x", "v"];
    const PARAMETERS: &'static [&'static str] = &["w", "w2"];
    const VARIABLES: &'static [&'static str] = &["x", "v", "E", "der(x)", "der(v)"];
    const SOURCE: &'static str = "der(x) = v; der(v) = -w2 * x; E = (v^2 + w2 x^2) / 2";
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        p[0] = given[0].unwrap_or(1.0);
        p[1] = given[1].unwrap_or(p[0] * p[0]);
    }
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::one();
        x0[1] = T::zero();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        _t: T,
        x: &[T],
        p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = x[1];
        dx[1] = -(p[1] * x[0]);
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        out[1] = x[1];
        out[2] = (x[1] * x[1] + p[1] * x[0] * x[0]) * 0.5;
        self.derivatives(t, x, p, s, &mut out[3..])
    }
    fn structure(&self) -> &'static Structure {
        &OSCILLATOR
    }
}

/// `x' = a·x·cos t`: `x(t) = x(0)·exp(a·sin t)`.
#[derive(Debug, Clone)]
pub struct Growth;
structure!(GROWTH, "x");

impl Model for Growth {
    const NAME: &'static str = "Growth";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &["a"];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = a * x * cos(time)";
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        resolve(&[1.0], given, p);
    }
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::one();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = p[0] * x[0] * t.cos();
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn structure(&self) -> &'static Structure {
        &GROWTH
    }
}

/// `x' = 1` before `t = 0.5`, `−1` from then on; `announce` reports the
/// jump as a time event.
#[derive(Debug, Clone)]
pub struct Kinked {
    pub announce: bool,
}
structure!(KINKED, "x");

impl Model for Kinked {
    const NAME: &'static str = "Kinked";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &[];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = if time < 0.5 then 1 else -1";
    fn resolve_parameters(&self, _given: &[Option<f64>], _p: &mut [f64]) {}
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::zero();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        _x: &[T],
        _p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = if t < 0.5 { T::one() } else { -T::one() };
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn time_events(&self, _p: &[f64]) -> Vec<f64> {
        if self.announce { vec![0.5] } else { Vec::new() }
    }
    fn structure(&self) -> &'static Structure {
        &KINKED
    }
}

/// `a' = −a`, `b' = sqrt(0.5 − t)`: the derivative of `b` is NaN past 0.5.
#[derive(Debug, Clone)]
pub struct Blowup;
structure!(BLOWUP, "a", "b");

impl Model for Blowup {
    const NAME: &'static str = "Blowup";
    const STATES: &'static [&'static str] = &["a", "b"];
    const PARAMETERS: &'static [&'static str] = &[];
    const VARIABLES: &'static [&'static str] = &["a", "b", "der(a)", "der(b)"];
    const SOURCE: &'static str = "der(a) = -a; der(b) = sqrt(0.5 - time)";
    fn resolve_parameters(&self, _given: &[Option<f64>], _p: &mut [f64]) {}
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::one();
        x0[1] = T::zero();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        _p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = -x[0];
        dx[1] = (-t + 0.5).sqrt();
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[..2].copy_from_slice(x);
        self.derivatives(t, x, p, s, &mut out[2..])
    }
    fn structure(&self) -> &'static Structure {
        &BLOWUP
    }
}

/// `x' = 1`, but the model refuses to evaluate past `t = 0.5`.
#[derive(Debug, Clone)]
pub struct Failing;
structure!(FAILING, "x");

impl Model for Failing {
    const NAME: &'static str = "Failing";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &[];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = 1";
    fn resolve_parameters(&self, _given: &[Option<f64>], _p: &mut [f64]) {}
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::zero();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        _x: &[T],
        _p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        if t > 0.5 {
            return Err(ModelError::Evaluation {
                message: "t past 0.5".into(),
            });
        }
        dx[0] = T::one();
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn structure(&self) -> &'static Structure {
        &FAILING
    }
}

/// `x' = −x + a·sin(w·t)`, `x(0) = 1`; `a = 0`, `w = 20` by default.
#[derive(Debug, Clone)]
pub struct Forced;
structure!(FORCED, "x");

impl Model for Forced {
    const NAME: &'static str = "Forced";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &["a", "w"];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = -x + a * sin(w * time)";
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        resolve(&[0.0, 20.0], given, p);
    }
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::one();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = -x[0] + p[0] * (p[1] * t).sin();
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn structure(&self) -> &'static Structure {
        &FORCED
    }
}

/// `x' = x²`, `x(0) = 1`: blows up at `t = 1`.
#[derive(Debug, Clone)]
pub struct Riccati;
structure!(RICCATI, "x");

impl Model for Riccati {
    const NAME: &'static str = "Riccati";
    const STATES: &'static [&'static str] = &["x"];
    const PARAMETERS: &'static [&'static str] = &[];
    const VARIABLES: &'static [&'static str] = &["x", "der(x)"];
    const SOURCE: &'static str = "der(x) = x^2";
    fn resolve_parameters(&self, _given: &[Option<f64>], _p: &mut [f64]) {}
    fn initial_state<T: Scalar>(&self, _p: &[T], x0: &mut [T]) {
        x0[0] = T::one();
    }
    fn derivatives<T: Scalar, S: Slots>(
        &self,
        _t: T,
        x: &[T],
        _p: &[T],
        _s: &S,
        dx: &mut [T],
    ) -> Result<(), ModelError> {
        dx[0] = x[0] * x[0];
        Ok(())
    }
    fn observe<T: Scalar, S: Slots>(
        &self,
        t: T,
        x: &[T],
        p: &[T],
        s: &S,
        out: &mut [T],
    ) -> Result<(), ModelError> {
        out[0] = x[0];
        self.derivatives(t, x, p, s, &mut out[1..])
    }
    fn structure(&self) -> &'static Structure {
        &RICCATI
    }
}
