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
    pub model Gain { extends SISO; param k = 1.0; equations { y.s = k * u.s; } }

    /// `der(x) = k * u`, `y = x`; set the initial value with `x(init = ..)`.
    pub model Integrator {
        extends SISO;
        param k = 1.0;
        var x;
        equations { der(x) = k * u.s; y.s = x; }
    }

    /// The first-order lag `T * der(x) + x = k * u`, `y = x`.
    pub model FirstOrder {
        extends SISO;
        param k = 1.0, T = 1.0;
        var x;
        equations { T * der(x) + x = k * u.s; y.s = x; }
    }

    /// `y = offset + amplitude * sin(2π f (time - start_time) + phase)` from `start_time` on, `offset` before.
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
    pub model Constant { y: RealSignal; param k = 1.0; equations { y.s = k; } }

    /// `y = u1 - u2`: the control error of a feedback loop.
    pub model Feedback {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        equations { y.s = u1.s - u2.s; }
    }

    /// `y = u1 * u2`.
    pub model Product {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        equations { y.s = u1.s * u2.s; }
    }

    /// `y = k1 * u1 + k2 * u2`.
    pub model Add {
        u1: RealSignal;
        u2: RealSignal;
        y: RealSignal;
        param k1 = 1.0, k2 = 1.0;
        equations { y.s = k1 * u1.s + k2 * u2.s; }
    }

    /// The PI controller `y = k (u + x / T)`, `der(x) = u` (Modelica's
    /// `PI` with `k` and `T`); set the integral's start with `x(init = ..)`.
    pub model PI {
        extends SISO;
        param k = 1.0, T = 1.0;
        var x;
        equations { der(x) = u.s; y.s = k * (u.s + x / T); }
    }

    /// The filtered derivative `y ≈ k · du/dt`: `T der(x) = u - x`,
    /// `y = (k / T) (u - x)` (Modelica's `Derivative`; `T` the filter time).
    pub model Derivative {
        extends SISO;
        param k = 1.0, T = 0.01;
        var x;
        equations { T * der(x) = u.s - x; y.s = k / T * (u.s - x); }
    }

    /// The second-order system `y'' + 2 D w y' + w² y = k w² u` (Modelica's
    /// `SecondOrder` with gain `k`, angular frequency `w` and damping `D`);
    /// set the start with `y_(init = ..)`, `yd(init = ..)`.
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
    pub model Limiter {
        extends SISO;
        param uMax = 1.0, uMin = -1.0;
        equations { y.s = max(min(u.s, uMax), uMin); }
    }

    /// A ramp: `y = offset` before `start_time`, rising by `height` over
    /// `duration`, then `offset + height`.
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
