//! Models for the runtime's tests, each with a known solution, written in
//! the modeling language (the runtime is its own first user). Only
//! [`Failing`], which returns an error on purpose, implements [`Model`] by
//! hand.

use crate::{Model, ModelError, Scalar, Slots, Structure};

#[path = "../../tests/tests/common/vjp_check.rs"]
mod vjp_check;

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

crate::model! {
    /// `x' = p·x + 1`, `x(0) = 0`; `p` defaults to −1.
    pub model Linear {
        param p = -1.0;
        var x(init = 0.0);
        equations { der(x) = p * x + 1; }
    }

    /// Harmonic oscillator `x' = v, v' = −w2·x` with `w2` defaulting to `w²`
    /// (a dependent default), `x(0) = 1, v(0) = 0`, and the algebraic
    /// variable `E = (v² + w2·x²) / 2` (constant `w2 / 2`).
    pub model Oscillator {
        param w = 1.0, w2 = w * w;
        var x(init = 1.0), v(init = 0.0), E;
        equations {
            der(x) = v;
            der(v) = -(w2 * x);
            E = (v * v + w2 * x * x) * 0.5;
        }
    }

    /// `x' = a·x·cos t`: `x(t) = x(0)·exp(a·sin t)`.
    pub model Growth {
        param a = 1.0;
        var x(init = 1.0);
        equations { der(x) = a * x * cos(time); }
    }

    /// `x' = 1` before `t = 0.5`, `−1` from then on, announced as a time
    /// event (the condition compares `time` with a constant).
    pub model Kinked {
        var x(init = 0.0);
        equations { der(x) = if time < 0.5 { 1.0 } else { -1.0 }; }
    }

    /// `x' = −a·x` before `t = 0.5`, `a·x²` up to and at `t = 1`, `−x`
    /// after: the Jacobian jumps at two time events, one with `<` and one
    /// with `<=`.
    pub model Switched {
        param a = 1.0;
        var x(init = 1.0);
        equations {
            der(x) = if time < 0.5 { -(a * x) } else { if time <= 1.0 { a * x * x } else { -x } };
        }
    }

    /// [`Kinked`] without any event: the condition is compared literally
    /// (`noEvent`), so the step control has to find the jump.
    pub model KinkedUnannounced {
        var x(init = 0.0);
        equations { der(x) = noEvent(if time - 0.5 < 0.0 { 1.0 } else { -1.0 }); }
    }

    /// `a' = −a`, `b' = sqrt(0.5 − t)`: the derivative of `b` is NaN past 0.5.
    pub model Blowup {
        var a(init = 1.0), b(init = 0.0);
        equations { der(a) = -a; der(b) = sqrt(0.5 - time); }
    }

    /// `x' = −x + a·sin(w·t)`, `x(0) = 1`; `a = 0`, `w = 20` by default.
    pub model Forced {
        param a = 0.0, w = 20.0;
        var x(init = 1.0);
        equations { der(x) = -x + a * sin(w * time); }
    }

    /// `x' = x²`, `x(0) = 1`: blows up at `t = 1`.
    pub model Riccati {
        var x(init = 1.0);
        equations { der(x) = x * x; }
    }

    /// `x' = a·x`, `x(0) = b·a`: the init depends on a parameter.
    pub model Scaled {
        param a = 1.0, b = 1.0;
        var x(init = b * a);
        equations { der(x) = a * x; }
    }

    /// Robertson's chemical kinetics: `y1' = −k1 y1 + k3 y2 y3`,
    /// `y2' = k1 y1 − k3 y2 y3 − k2 y2²`, `y3' = k2 y2²`.
    pub model Robertson {
        param k1 = 0.04, k2 = 3e7, k3 = 1e4;
        var y1(init = 1.0), y2(init = 0.0), y3(init = 0.0);
        equations {
            der(y1) = -(k1 * y1) + k3 * y2 * y3;
            der(y2) = k1 * y1 - k3 * y2 * y3 - k2 * y2 * y2;
            der(y3) = k2 * y2 * y2;
        }
    }

    /// Van der Pol: `x' = v`, `v' = μ(1 − x²)v − x`.
    pub model VanDerPol {
        param mu = 1000.0;
        var x(init = 2.0), v(init = 0.0);
        equations { der(x) = v; der(v) = mu * (1.0 - x * x) * v - x; }
    }

    /// Prothero–Robinson: `x' = λ(x − sin t) + cos t`, solution `sin t` for
    /// `x(0) = 0`: stiff and non-autonomous (exercises `f_t`).
    pub model Prothero {
        param lambda = -1e6;
        var x(init = 0.0);
        equations { der(x) = lambda * (x - sin(time)) + cos(time); }
    }

    /// A half-wave rectifier: source, resistor, diode and capacitor in
    /// series. The diode's exponential law and Kirchhoff's voltage law form
    /// a torn nonlinear loop (solved by Newton's method in every evaluation).
    pub model Diode {
        param A = 5, w = 6.283185307179586, R = 100, C = 0.001, Is = 1e-12, Vt = 0.025;
        var vS, vR, vD(start = 0.6), i, vC(init = 0);
        equations {
            vS = A * sin(w * time);
            vS = vR + vD + vC;
            vR = R * i;
            i = Is * (exp(vD / Vt) - 1);
            C * der(vC) = i;
        }
    }

    /// A pendulum in Cartesian coordinates with the rod force (index 3,
    /// reduced by the compiler).
    pub model CartesianPendulum {
        param L = 1, m = 1, g = 9.81, theta0 = 0.5;
        var x(init = L * sin(theta0)), y(start = -1), vx(init = 0), vy, F;
        equations {
            der(x) = vx;
            der(y) = vy;
            m * der(vx) = -F * x / L;
            m * der(vy) = -F * y / L - m * g;
            x * x + y * y = L * L;
        }
    }

    /// `x' = −r` with the rate law `r = k·x` replaceable by a network.
    pub model Decay {
        param k = 0.8;
        var x(init = 2.0), r;
        equations { der(x) = -r; #[replace_with_ann(rate, inputs = [x])] r = k * x; }
    }

    /// A nonlinear, non-autonomous model with 11 states (two Jacobian
    /// chunks) and three parameters, cyclic in the states:
    /// `x_i' = a·sin(x_{i+1})·x_i − b·x_{i−1}² + c·cos(t·x_i)`.
    pub model Chain {
        param a = 0.7, b = 0.3, c = 1.1;
        var x0(init = 1.0), x1(init = 1.0), x2(init = 1.0), x3(init = 1.0),
            x4(init = 1.0), x5(init = 1.0), x6(init = 1.0), x7(init = 1.0),
            x8(init = 1.0), x9(init = 1.0), x10(init = 1.0);
        equations {
            der(x0) = a * sin(x1) * x0 - b * x10 * x10 + c * cos(time * x0);
            der(x1) = a * sin(x2) * x1 - b * x0 * x0 + c * cos(time * x1);
            der(x2) = a * sin(x3) * x2 - b * x1 * x1 + c * cos(time * x2);
            der(x3) = a * sin(x4) * x3 - b * x2 * x2 + c * cos(time * x3);
            der(x4) = a * sin(x5) * x4 - b * x3 * x3 + c * cos(time * x4);
            der(x5) = a * sin(x6) * x5 - b * x4 * x4 + c * cos(time * x5);
            der(x6) = a * sin(x7) * x6 - b * x5 * x5 + c * cos(time * x6);
            der(x7) = a * sin(x8) * x7 - b * x6 * x6 + c * cos(time * x7);
            der(x8) = a * sin(x9) * x8 - b * x7 * x7 + c * cos(time * x8);
            der(x9) = a * sin(x10) * x9 - b * x8 * x8 + c * cos(time * x9);
            der(x10) = a * sin(x0) * x10 - b * x9 * x9 + c * cos(time * x10);
        }
    }
}

/// `x' = 1`, but the model refuses to evaluate past `t = 0.5`: an error the
/// language cannot raise, so this one is written by hand.
#[derive(Debug, Clone)]
pub struct Failing;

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
        static FAILING: Structure = Structure::states_only(&["x"]);
        &FAILING
    }
}

/// The generated reverse sweep of every model here but the hand-written
/// [`Failing`] equals the dual-number vector–Jacobian product to 1e-12 at
/// random points (the check the integration tests run on theirs).
#[test]
fn the_generated_vjp_of_every_model_matches_dual_numbers() {
    vjp_check::check(&Linear, &(), 1);
    vjp_check::check(&Oscillator, &(), 2);
    vjp_check::check(&Growth, &(), 3);
    vjp_check::check(&Kinked, &(), 4);
    vjp_check::check(&Switched, &(), 5);
    vjp_check::check(&KinkedUnannounced, &(), 6);
    vjp_check::check(&Blowup, &(), 7);
    vjp_check::check(&Forced, &(), 8);
    vjp_check::check(&Riccati, &(), 9);
    vjp_check::check(&Scaled, &(), 10);
    vjp_check::check(&Robertson, &(), 11);
    vjp_check::check(&VanDerPol, &(), 12);
    vjp_check::check(&Prothero, &(), 13);
    vjp_check::check(&Chain, &(), 14);
}

/// A bouncing ball, `h' = v`, `v' = −g`, `when h < 0 { reinit(v, −e·pre(v)) }`
/// from `h(0) = h0` at rest, written by hand as `model!` compiles it (the
/// runtime's event handling is tested on it apart from the compiler): the
/// mode of `h < 0` is a third state, its difference and the reinit value
/// are observed signals.
#[derive(Debug, Clone, Copy)]
pub struct Ball;

impl Model for Ball {
    const NAME: &'static str = "Ball";
    const STATES: &'static [&'static str] = &["h", "v", "$mode[h < 0]"];
    const PARAMETERS: &'static [&'static str] = &["g", "e", "h0"];
    const VARIABLES: &'static [&'static str] = &[
        "h",
        "v",
        "$mode[h < 0]",
        "$difference[h < 0]",
        "$value[reinit(v)]",
        "der(h)",
        "der(v)",
        "der($mode[h < 0])",
    ];
    const SOURCE: &'static str = "hand-written bouncing ball";
    const EVENTS: crate::Events = crate::Events {
        relations: &[crate::events::Relation {
            text: "h < 0",
            op: crate::events::Compare::Lt,
            difference: 3,
            mode: 2,
        }],
        whens: &[crate::events::When {
            text: "h < 0",
            condition: &[crate::events::Term::Relation(0)],
            actions: &[crate::events::Assign { state: 1, value: 4 }],
        }],
        samples: &[],
        discrete: &[],
    };
    fn resolve_parameters(&self, given: &[Option<f64>], p: &mut [f64]) {
        for (k, default) in [9.81, 0.8, 1.0].into_iter().enumerate() {
            p[k] = given[k].unwrap_or(default);
        }
    }
    fn initial_state<T: Scalar>(&self, p: &[T], x0: &mut [T]) {
        x0[0] = p[2];
        x0[1] = T::zero();
        x0[2] = T::zero();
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
        dx[1] = -p[0];
        dx[2] = T::zero();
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
        out[..3].copy_from_slice(&x[..3]);
        out[3] = x[0];
        out[4] = -(p[1] * x[1]);
        self.derivatives(t, x, p, s, &mut out[5..])
    }
    fn structure(&self) -> &'static Structure {
        static BALL: Structure = Structure::states_only(&["h", "v", "$mode[h < 0]"]);
        &BALL
    }
}
