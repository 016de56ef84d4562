//! Signal blocks: a [`RealSignal`] carries one value `s` from an output to
//! the inputs connected to it (a potential without a flow, so connected
//! signals are equal).
//!
//! ```
//! use modia_runtime::library::blocks::{FirstOrder, Step};
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     /// A unit step into `k / (T s + 1)`.
//!     model StepResponse {
//!         step: Step(height = 1.0);
//!         lag: FirstOrder(k = 2.0, T = 0.5);
//!         connect(step.y, lag.u);
//!     }
//! }
//!
//! let sol = Simulation::new(StepResponse).simulate(0.0, 1.0, &Options::default()).unwrap();
//! let exact = 2.0 * (1.0 - (-2.0f64).exp());
//! assert!((sol.at("lag.y.s", 1.0).unwrap() - exact).abs() < 1e-3);
//! ```

crate::model! {
    /// A real signal.
    pub connector RealSignal { potential s; }

    /// A block with one input `u` and one output `y`.
    pub partial model SISO { u: RealSignal; y: RealSignal; }

    /// `y = k * u`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Gain, Integrator, Sine};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `3 · sin(2π t)`, integrated: `3 (1 - cos(2π t)) / (2π)`.
    ///     model Use {
    ///         wave: Sine(amplitude = 1.0, f = 1.0); k: Gain(k = 3.0); area: Integrator(x(init = 0.0));
    ///         connect(wave.y, k.u); connect(k.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// let w = 2.0 * std::f64::consts::PI;
    /// assert!((sol.at("k.y.s", 0.1)? - 3.0 * (w * 0.1).sin()).abs() < 1e-12);
    /// assert!((sol.at("area.x", 0.3)? - 3.0 * (1.0 - (w * 0.3).cos()) / w).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Gain { extends SISO; param k = 1.0; equations { y.s = k * u.s; } }

    /// `der(x) = k * u`, `y = x`; set the initial value with `x(init = ..)`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, Integrator};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `2 ∫ 1.5 dt` from 1: `1 + 3 t`.
    ///     model Use {
    ///         level: Constant(k = 1.5); area: Integrator(k = 2.0, x(init = 1.0));
    ///         connect(level.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("area.y.s", 1.0)? - 4.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Integrator {
        extends SISO;
        param k = 1.0;
        var x;
        equations { der(x) = k * u.s; y.s = x; }
    }

    /// The first-order lag `T * der(x) + x = k * u`, `y = x`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, FirstOrder};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A unit input into `2 / (0.5 s + 1)` from 0: `2 (1 - e^(-2 t))`.
    ///     model Use {
    ///         level: Constant(k = 1.0); lag: FirstOrder(k = 2.0, T = 0.5, x(init = 0.0));
    ///         connect(level.y, lag.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("lag.y.s", 1.0)? - 2.0 * (1.0 - (-2.0f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model FirstOrder {
        extends SISO;
        param k = 1.0, T = 1.0;
        var x;
        equations { T * der(x) + x = k * u.s; y.s = x; }
    }

    /// `y = offset + amplitude * sin(2π f (time - start_time) + phase)` from `start_time` on, `offset` before.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Integrator, Sine};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `0.5 + 2 sin(π (t - 0.2) + 0.1)` from 0.2 s, 0.5 before; integrated.
    ///     model Use {
    ///         wave: Sine(amplitude = 2.0, f = 0.5, phase = 0.1, offset = 0.5, start_time = 0.2);
    ///         area: Integrator(x(init = 0.0));
    ///         connect(wave.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// let pi = std::f64::consts::PI;
    /// assert_eq!(sol.at("wave.y.s", 0.1)?, 0.5);
    /// assert!((sol.at("wave.y.s", 0.7)? - (0.5 + 2.0 * (pi * 0.5 + 0.1).sin())).abs() < 1e-12);
    /// let exact = 0.5 + 2.0 * (0.1f64.cos() - (pi * 0.8 + 0.1).cos()) / pi;
    /// assert!((sol.at("area.x", 1.0)? - exact).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Sine {
        y: RealSignal;
        param amplitude = 1.0, f = 1.0, phase = 0.0, offset = 0.0, start_time = 0.0;
        equations {
            y.s = offset + if time < start_time { 0.0 } else {
                amplitude * sin(6.283185307179586 * f * (time - start_time) + phase)
            };
        }
    }

    /// `y = k`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, Integrator};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `y = 4`, integrated: `4 t`.
    ///     model Use {
    ///         level: Constant(k = 4.0); area: Integrator(x(init = 0.0));
    ///         connect(level.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert_eq!(sol.at("level.y.s", 0.5)?, 4.0);
    /// assert!((sol.at("area.x", 1.0)? - 4.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Constant { y: RealSignal; param k = 1.0; equations { y.s = k; } }

    /// `y = u1 - u2`: the control error of a feedback loop.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, Feedback, Integrator};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// An integrator closing the loop on 1: `x' = 1 - x`, `x = 1 - e^(-t)`.
    ///     model Use {
    ///         setpoint: Constant(k = 1.0); error: Feedback; x: Integrator(x(init = 0.0));
    ///         connect(setpoint.y, error.u1); connect(x.y, error.u2); connect(error.y, x.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("x.y.s", 1.0)? - (1.0 - (-1.0f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Feedback {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        equations { y.s = u1.s - u2.s; }
    }

    /// `y = u1 * u2`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Integrator, Product, Ramp};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `t · t` integrated: `t³ / 3`.
    ///     model Use {
    ///         t: Ramp(height = 10.0, duration = 10.0); square: Product; area: Integrator(x(init = 0.0));
    ///         connect(t.y, square.u1, square.u2); connect(square.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("area.x", 1.0)? - 1.0 / 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Product {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        equations { y.s = u1.s * u2.s; }
    }

    /// `y = k1 * u1 + k2 * u2`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Add, Constant, Integrator};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `2 · 1.5 - 1 · 0.5 = 2.5`, integrated: `2.5 t`.
    ///     model Use {
    ///         a: Constant(k = 1.5); b: Constant(k = 0.5); sum: Add(k1 = 2.0, k2 = -1.0); area: Integrator(x(init = 0.0));
    ///         connect(a.y, sum.u1); connect(b.y, sum.u2); connect(sum.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("area.x", 1.0)? - 2.5).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Add {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        param k1 = 1.0, k2 = 1.0;
        equations { y.s = k1 * u1.s + k2 * u2.s; }
    }

    /// The PI controller `y = k (u + x / T)`, `der(x) = u` (Modelica's
    /// `PI` with `k` and `T`); set the integral's start with `x(init = ..)`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, FirstOrder, Feedback, PI};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A PI (k = 1, T = 1) on the plant `1 / (s + 1)`: the loop is
    ///     /// `1 / (s + 1)` from the setpoint 1 (a pole-zero cancellation), so
    ///     /// `y = 1 - e^(-t)` and the error goes to 0.
    ///     model Use {
    ///         setpoint: Constant(k = 1.0); error: Feedback; control: PI(k = 1.0, T = 1.0, x(init = 0.0));
    ///         plant: FirstOrder(k = 1.0, T = 1.0, x(init = 0.0));
    ///         connect(setpoint.y, error.u1); connect(plant.y, error.u2);
    ///         connect(error.y, control.u); connect(control.y, plant.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("plant.y.s", 2.0)? - (1.0 - (-2.0f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PI {
        extends SISO;
        param k = 1.0, T = 1.0;
        var x;
        equations { der(x) = u.s; y.s = k * (u.s + x / T); }
    }

    /// The filtered derivative `y ≈ k · du/dt`: `T der(x) = u - x`,
    /// `y = (k / T) (u - x)` (Modelica's `Derivative`; `T` the filter time).
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Derivative, Ramp};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The filtered derivative of `t`: `1 - e^(-t / T)` with T = 0.01.
    ///     model Use {
    ///         t: Ramp(height = 10.0, duration = 10.0); rate: Derivative(k = 1.0, T = 0.01, x(init = 0.0));
    ///         connect(t.y, rate.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("rate.y.s", 0.02)? - (1.0 - (-2.0f64).exp())).abs() < 1e-8);
    /// assert!((sol.at("rate.y.s", 1.0)? - 1.0).abs() < 1e-6);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Derivative {
        extends SISO;
        param k = 1.0, T = 0.01;
        var x;
        equations { T * der(x) = u.s - x; y.s = k / T * (u.s - x); }
    }

    /// The second-order system `y'' + 2 D w y' + w² y = k w² u` (Modelica's
    /// `SecondOrder` with gain `k`, angular frequency `w` and damping `D`);
    /// set the start with `y_(init = ..)`, `yd(init = ..)`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, SecondOrder};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A unit step into `w² / (s² + 2 D w s + w²)`, critically damped (D = 1,
    ///     /// w = 2): `y = 1 - (1 + 2 t) e^(-2 t)`.
    ///     model Use {
    ///         step: Constant(k = 1.0); filter: SecondOrder(k = 1.0, w = 2.0, D = 1.0, y_(init = 0.0), yd(init = 0.0));
    ///         connect(step.y, filter.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("filter.y.s", 1.0)? - (1.0 - 3.0 * (-2.0f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SecondOrder {
        extends SISO;
        param k = 1.0, w = 1.0, D = 1.0;
        var y_, yd;
        equations { der(y_) = yd; der(yd) = w * (w * (k * u.s - y_) - 2 * D * yd); y.s = y_; }
    }

    /// A PID controller with output limits and anti-windup, as Modelica's
    /// `LimPID`: set point `u_s`, measurement `u_m`, output `y`;
    /// `v = k (wp·u_s − u_m + x_i + D)` with the integral
    /// `Ti der(x_i) = u_s − u_m + (y − v) / (k Ni)` (the last term bleeds
    /// the integral while the output is limited), the filtered derivative
    /// `D = Nd (wd·u_s − u_m − x_d)`, `(Td / Nd) der(x_d) = wd·u_s − u_m − x_d`,
    /// and `y = v` limited to `[yMin, yMax]` (switching at state events).
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Constant, Integrator, PID};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A PID (k = 1, Ti = 1, no derivative: Td tiny, wd = 0) holding an
    ///     /// integrator `x' = u` at the setpoint 1: the loop `x'' + x' + x = 1`
    ///     /// (within the limits ±10) from `x = 0`, `x' = 1`:
    ///     /// `x = 1 - e^(-t/2) (cos(ω t) - sin(ω t) / (2ω))`, ω = √3 / 2.
    ///     model Use {
    ///         setpoint: Constant(k = 1.0); control: PID(k = 1.0, Ti = 1.0, Td = 1e-4, Nd = 10.0, wd = 0.0,
    ///             yMax = 10.0, yMin = -10.0, x_i(init = 0.0), x_d(init = 0.0));
    ///         x: Integrator(x(init = 0.0));
    ///         connect(setpoint.y, control.u_s); connect(x.y, control.u_m); connect(control.y, x.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-8).solver(modia_runtime::Solver::Rodas4))?;
    /// let w = 3f64.sqrt() / 2.0;
    /// let exact = 1.0 - (-0.5f64).exp() * (w.cos() - w.sin() / (2.0 * w));
    /// assert!((sol.at("x.y.s", 1.0)? - exact).abs() < 1e-3);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PID {
        u_s: RealSignal;
        u_m: RealSignal;
        y: RealSignal;
        param k = 1.0, Ti = 0.5, Td = 0.1, yMax = 1.0, yMin = -1.0;
        param wp = 1.0, wd = 0.0, Ni = 0.9, Nd = 10.0;
        var x_i, x_d, v;
        equations {
            Ti * der(x_i) = u_s.s - u_m.s + (y.s - v) / (k * Ni);
            Td / Nd * der(x_d) = wd * u_s.s - u_m.s - x_d;
            v = k * (wp * u_s.s - u_m.s + x_i + Nd * (wd * u_s.s - u_m.s - x_d));
            y.s = max(min(v, yMax), yMin);
        }
    }

    /// `y = u` limited to `[uMin, uMax]`; the limits switch at state events.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Integrator, Limiter, Ramp};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A ramp `t` clipped at 0.5, integrated: `t² / 2` to 0.5 s, then `0.125 + 0.5 (t - 0.5)`.
    ///     model Use {
    ///         t: Ramp(height = 10.0, duration = 10.0); clip: Limiter(uMax = 0.5, uMin = -0.5);
    ///         area: Integrator(x(init = 0.0));
    ///         connect(t.y, clip.u); connect(clip.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("area.x", 1.0)? - 0.375).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Limiter {
        extends SISO;
        param uMax = 1.0, uMin = -1.0;
        equations { y.s = max(min(u.s, uMax), uMin); }
    }

    /// A ramp: `y = offset` before `start_time`, rising by `height` over
    /// `duration`, then `offset + height`.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Integrator, Ramp};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 → 3 from 0.5 s to 1.5 s (offset 1, height 2), integrated to 2 s: `1·2 + 2·(0.5 + 0.5)`.
    ///     model Use {
    ///         ramp: Ramp(offset = 1.0, height = 2.0, duration = 1.0, start_time = 0.5); area: Integrator(x(init = 0.0));
    ///         connect(ramp.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("ramp.y.s", 1.0)? - 2.0).abs() < 1e-12);
    /// assert!((sol.at("area.x", 2.0)? - 4.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Ramp {
        y: RealSignal;
        param height = 1.0, duration = 1.0, offset = 0.0, start_time = 0.0;
        equations {
            y.s = offset + if time < start_time { 0.0 } else if time < start_time + duration {
                (time - start_time) * height / duration
            } else {
                height
            };
        }
    }

    /// `y = offset` before `start_time`, `offset + height` from then on.
    ///
    /// ```
    /// use modia_runtime::library::blocks::{Integrator, Step};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 0.5 before 1 s, 2.5 after (offset 0.5, height 2), integrated to 2 s: `0.5 + 2.5`.
    ///     model Use {
    ///         step: Step(offset = 0.5, height = 2.0, start_time = 1.0); area: Integrator(x(init = 0.0));
    ///         connect(step.y, area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("area.x", 2.0)? - 3.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Step {
        y: RealSignal;
        param height = 1.0, offset = 0.0, start_time = 0.0;
        equations { y.s = offset + if time < start_time { 0.0 } else { height }; }
    }

    /// Piecewise-linear interpolation in a table of time and values
    /// (Modelica's `CombiTimeTable`): `table = [[t1, a1, b1], [t2, a2, b2], ..]`
    /// (times non-decreasing in the first column, at least two rows; a time
    /// written twice makes a jump) gives the outputs `y[1]`, `y[2]`, ...,
    /// one per value column, each `offset` plus the table's column at
    /// `(time - shiftTime) / timeScale`. The sizes follow the table it is
    /// given, written inline or read from a file at build time
    /// (`table = csv("drive.csv")`). Every breakpoint is a time event, so
    /// the solver steps onto each kink exactly.
    ///
    /// `smoothness` (a constant): 1 linear segments (default), 3 constant
    /// segments (each row's values held until the next row's time).
    /// `extrapolation` (a constant) before the first and after the last
    /// row: 1 holds the first/last row, 2 continues the first/last segment
    /// linearly (the default, as in Modelica).
    ///
    /// ```
    /// use modia_runtime::library::blocks::{CombiTimeTable, Integrator};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The integral of a triangle of height 2 from 0 to 2 s.
    ///     model Area {
    ///         input: CombiTimeTable(table = [[0.0, 0.0], [1.0, 2.0], [2.0, 0.0], [3.0, 0.0]]);
    ///         area: Integrator(x(init = 0.0));
    ///         connect(input.y[1], area.u);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Area).simulate(0.0, 3.0, &Options::default()).unwrap();
    /// assert!((sol.at("area.x", 3.0).unwrap() - 2.0).abs() < 1e-9);
    /// ```
    pub model CombiTimeTable {
        const n = size(table, 1);
        const m = size(table, 2) - 1;
        const smoothness = 1;
        const extrapolation = 2;
        param table[n, m + 1] = [[0.0, 0.0], [1.0, 1.0]];
        param offset = 0.0, shiftTime = 0.0, timeScale = 1.0;
        y: [RealSignal; m];
        var segment[m, n - 1];
        equations {
            for j in 1..=m {
                for k in 1..=n - 1 {
                    segment[j, k] = if time >= shiftTime + timeScale * table[k, 1]
                        && time < shiftTime + timeScale * table[k + 1, 1]
                    {
                        if smoothness == 3 { table[k, j + 1] } else {
                            table[k, j + 1] + (table[k + 1, j + 1] - table[k, j + 1])
                                * ((time - shiftTime) / timeScale - table[k, 1])
                                / (table[k + 1, 1] - table[k, 1])
                        }
                    } else {
                        0.0
                    };
                }
                y[j].s = offset + if time < shiftTime + timeScale * table[1, 1] {
                    if extrapolation == 1 || smoothness == 3 { table[1, j + 1] } else {
                        table[1, j + 1] + (table[2, j + 1] - table[1, j + 1])
                            * ((time - shiftTime) / timeScale - table[1, 1])
                            / (table[2, 1] - table[1, 1])
                    }
                } else if time >= shiftTime + timeScale * table[n, 1] {
                    if extrapolation == 1 || smoothness == 3 { table[n, j + 1] } else {
                        table[n, j + 1] + (table[n, j + 1] - table[n - 1, j + 1])
                            * ((time - shiftTime) / timeScale - table[n, 1])
                            / (table[n, 1] - table[n - 1, 1])
                    }
                } else {
                    sum(segment[j, 1:n - 1])
                };
            }
        }
    }
}
