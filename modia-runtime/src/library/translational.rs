//! One-dimensional translational mechanics: a [`Flange`] carries the
//! position `s` (m) and the force `f` (N) acting on the component.
//!
//! ```
//! use modia_runtime::library::translational::{Damper, Fixed, Mass, Spring};
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     /// A mass on a spring and a damper, released 0.5 m from rest.
//!     model SpringMass {
//!         mass: Mass(m = 1.0, s(init = 0.5), v(init = 0.0));
//!         spring: Spring(c = 4.0);
//!         damper: Damper(d = 0.4);
//!         wall: Fixed;
//!         connect(wall.flange, spring.flange_a, damper.flange_a);
//!         connect(spring.flange_b, damper.flange_b, mass.flange_a);
//!     }
//! }
//!
//! let sol = Simulation::new(SpringMass).simulate(0.0, 2.0, &Options::default().rtol(1e-8)).unwrap();
//! let (delta, wd) = (0.2f64, (4.0f64 - 0.04).sqrt());
//! let exact = 0.5 * (-2.0 * delta).exp() * ((2.0 * wd).cos() + delta / wd * (2.0 * wd).sin());
//! assert!((sol.at("mass.s", 2.0).unwrap() - exact).abs() < 1e-6);
//! ```

crate::model! {
    /// A translational port: position `s` and the force `f` acting on the component.
    pub connector Flange { potential s(unit = "m"); flow f(unit = "N"); }

    /// A sliding mass moving with both flanges: `m * der(v) = flange_a.f + flange_b.f`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, translational::{Force, Mass}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 N on 4 kg: `v = t / 2`.
    ///     model Use {
    ///         level: Constant(k = 2.0); push: Force; m: Mass(m = 4.0, s(init = 0.0), v(init = 0.0));
    ///         connect(level.y, push.f); connect(push.flange, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.v", 1.0)? - 0.5).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Mass {
        flange_a: Flange;
        flange_b: Flange;
        param m(unit = "kg") = 1.0;
        var s(unit = "m"), v(unit = "m/s"), a(unit = "m/s2");
        equations {
            s = flange_a.s;
            s = flange_b.s;
            v = der(s);
            a = der(v);
            #[name(newton)]
            m * a = flange_a.f + flange_b.f;
        }
    }

    /// A sliding mass between hard stops at `smin` and `smax`: free, `m a`
    /// is the force of the flanges; at a stop, it rests there while the
    /// force pushes it into the stop. Hitting a stop is inelastic (`v` is
    /// reset to 0, a state event); it leaves where the force reverses. The
    /// discrete `mode` is `1` at the upper stop, `-1` at the lower, `0`
    /// free. Start it between the stops.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, translational::{Force, Stop}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 N on 1 kg from rest at 0: it reaches the stop at 1 m after 1 s and rests there.
    ///     model Use {
    ///         level: Constant(k = 2.0); push: Force; m: Stop(m = 1.0, smax = 1.0, smin = -1.0, s(init = 0.0), v(init = 0.0));
    ///         connect(level.y, push.f); connect(push.flange, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 2.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.s", 0.5)? - 0.25).abs() < 1e-9);
    /// assert!((sol.at("m.s", 2.0)? - 1.0).abs() < 1e-9);
    /// assert!(sol.at("m.v", 2.0)?.abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Stop {
        flange_a: Flange;
        flange_b: Flange;
        param m(unit = "kg") = 1.0, smax(unit = "m") = 1.0, smin(unit = "m") = -1.0;
        discrete var mode(init = 0.0);
        var s(unit = "m"), v(unit = "m/s"), a(unit = "m/s2"), f(unit = "N");
        equations {
            s = flange_a.s;
            s = flange_b.s;
            v = der(s);
            a = der(v);
            f = flange_a.f + flange_b.f;
            m * a = if mode > 0.5 || mode < -0.5 { 0.0 } else { f };
            // Free: a hit; at a stop: the force turning away from it.
            when (s > smax && v > 0 && mode < 0.5) || (s < smin && v < 0 && mode > -0.5)
                || (mode > 0.5 && f < 0) || (mode < -0.5 && f > 0) {
                reinit(v, noEvent(if mode > 0.5 || mode < -0.5 { v } else { 0.0 }));
                mode = noEvent(if mode > 0.5 || mode < -0.5 { 0.0 } else {
                    if v > 0 { if f >= 0 { 1.0 } else { 0.0 } } else { if f <= 0 { -1.0 } else { 0.0 } }
                });
            }
        }
    }

    /// Two flanges with the relative position `s_rel = flange_b.s - flange_a.s`
    /// and the force `f` transmitted between them.
    pub partial model Compliant {
        flange_a: Flange;
        flange_b: Flange;
        var s_rel(unit = "m"), f(unit = "N");
        equations {
            s_rel = flange_b.s - flange_a.s;
            flange_b.f = f;
            flange_a.f = -f;
        }
    }

    /// A linear spring: `f = c * (s_rel - s_rel0)`.
    ///
    /// ```
    /// use modia_runtime::library::translational::{Fixed, Mass, Spring};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 kg on a 4 N/m spring from 1 m: `s = cos(2 t)`.
    ///     model Use {
    ///         wall: Fixed; c: Spring(c = 4.0); m: Mass(m = 1.0, s(init = 1.0), v(init = 0.0));
    ///         connect(wall.flange, c.flange_a); connect(c.flange_b, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.s", 1.0)? - 2.0f64.cos()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Spring { extends Compliant; param c(unit = "N/m") = 1.0, s_rel0(unit = "m") = 0.0; equations { f = c * (s_rel - s_rel0); } }

    /// A linear damper: `f = d * v_rel` with the relative velocity
    /// `v_rel = der(flange_b.s) - der(flange_a.s)` (written with the
    /// flanges' positions, which alias elimination joins with the states of
    /// the connected masses).
    ///
    /// ```
    /// use modia_runtime::library::translational::{Damper, Fixed, Mass};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 kg at 1 m/s against 2 N·s/m: `v = e^(-2 t)`.
    ///     model Use {
    ///         wall: Fixed; d: Damper(d = 2.0); m: Mass(m = 1.0, s(init = 0.0), v(init = 1.0));
    ///         connect(wall.flange, d.flange_a); connect(d.flange_b, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.v", 1.0)? - (-2.0f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Damper {
        extends Compliant;
        param d(unit = "N.s/m") = 1.0;
        var v_rel(unit = "m/s");
        equations { v_rel = der(flange_b.s) - der(flange_a.s); #[name(law)] f = d * v_rel; }
    }

    /// A spring and a damper in parallel: `f = c (s_rel - s_rel0) + d v_rel`.
    ///
    /// ```
    /// use modia_runtime::library::translational::{Fixed, Mass, SpringDamper};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// Critically damped (c = 1, d = 2, m = 1) from 1 m: `s = (1 + t) e^(-t)`.
    ///     model Use {
    ///         wall: Fixed; cd: SpringDamper(c = 1.0, d = 2.0); m: Mass(m = 1.0, s(init = 1.0), v(init = 0.0));
    ///         connect(wall.flange, cd.flange_a); connect(cd.flange_b, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.s", 1.0)? - 2.0 * (-1.0f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SpringDamper {
        extends Compliant;
        param c(unit = "N/m") = 1.0, d(unit = "N.s/m") = 1.0, s_rel0(unit = "m") = 0.0;
        var v_rel(unit = "m/s");
        equations { v_rel = der(flange_b.s) - der(flange_a.s); f = c * (s_rel - s_rel0) + d * v_rel; }
    }

    /// A force from the signal `f` (N) driving `flange`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Ramp, translational::{Force, Mass}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A force rising by 1 N/s on 1 kg from rest: `v = t² / 2`.
    ///     model Use {
    ///         ramp: Ramp(height = 10.0, duration = 10.0); push: Force; m: Mass(m = 1.0, s(init = 0.0), v(init = 0.0));
    ///         connect(ramp.y, push.f); connect(push.flange, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.v", 1.0)? - 0.5).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Force {
        flange: Flange;
        f: super::blocks::RealSignal;
        equations { flange.f = -f.s; }
    }

    /// The position `s = flange.s` as a signal (no force on the flange).
    ///
    /// ```
    /// use modia_runtime::library::translational::{Mass, PositionSensor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The position `s = 1 + 2 t` of a free mass as a signal.
    ///     model Use {
    ///         m: Mass(m = 1.0, s(init = 1.0), v(init = 2.0)); sensor: PositionSensor;
    ///         connect(m.flange_b, sensor.flange);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.s.s", 1.0)? - 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PositionSensor {
        flange: Flange;
        s: super::blocks::RealSignal;
        equations { s.s = flange.s; flange.f = 0.0; }
    }

    /// The velocity `v = der(flange.s)` as a signal (no force on the flange).
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, translational::{Force, Mass, SpeedSensor}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The speed `v = 2 t` of 1 kg pushed by 2 N as a signal.
    ///     model Use {
    ///         level: Constant(k = 2.0); push: Force; m: Mass(m = 1.0, s(init = 0.0), v(init = 0.0)); sensor: SpeedSensor;
    ///         connect(level.y, push.f); connect(push.flange, m.flange_a); connect(m.flange_b, sensor.flange);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.v.s", 1.0)? - 2.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SpeedSensor {
        flange: Flange;
        v: super::blocks::RealSignal;
        equations { v.s = der(flange.s); flange.f = 0.0; }
    }

    /// The housing: `flange.s = s0`.
    ///
    /// ```
    /// use modia_runtime::library::translational::{Fixed, Mass, Spring};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A wall at 0.5 m: the mass swings about it, `s = 0.5 + 0.5 cos(t)`.
    ///     model Use {
    ///         wall: Fixed(s0 = 0.5); c: Spring(c = 1.0); m: Mass(m = 1.0, s(init = 1.0), v(init = 0.0));
    ///         connect(wall.flange, c.flange_a); connect(c.flange_b, m.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("m.s", 1.0)? - (0.5 + 0.5 * 1.0f64.cos())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Fixed { flange: Flange; param s0(unit = "m") = 0.0; equations { flange.s = s0; } }
}
