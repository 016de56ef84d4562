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
    pub model Spring { extends Compliant; param c(unit = "N/m") = 1.0, s_rel0(unit = "m") = 0.0; equations { f = c * (s_rel - s_rel0); } }

    /// A linear damper: `f = d * v_rel` with the relative velocity
    /// `v_rel = der(flange_b.s) - der(flange_a.s)` (written with the
    /// flanges' positions, which alias elimination joins with the states of
    /// the connected masses).
    pub model Damper {
        extends Compliant;
        param d(unit = "N.s/m") = 1.0;
        var v_rel(unit = "m/s");
        equations { v_rel = der(flange_b.s) - der(flange_a.s); #[name(law)] f = d * v_rel; }
    }

    /// A spring and a damper in parallel: `f = c (s_rel - s_rel0) + d v_rel`.
    pub model SpringDamper {
        extends Compliant;
        param c(unit = "N/m") = 1.0, d(unit = "N.s/m") = 1.0, s_rel0(unit = "m") = 0.0;
        var v_rel(unit = "m/s");
        equations { v_rel = der(flange_b.s) - der(flange_a.s); f = c * (s_rel - s_rel0) + d * v_rel; }
    }

    /// A force from the signal `f` (N) driving `flange`.
    pub model Force {
        flange: Flange;
        f: super::blocks::RealSignal;
        equations { flange.f = -f.s; }
    }

    /// The position `s = flange.s` as a signal (no force on the flange).
    pub model PositionSensor {
        flange: Flange;
        s: super::blocks::RealSignal;
        equations { s.s = flange.s; flange.f = 0.0; }
    }

    /// The velocity `v = der(flange.s)` as a signal (no force on the flange).
    pub model SpeedSensor {
        flange: Flange;
        v: super::blocks::RealSignal;
        equations { v.s = der(flange.s); flange.f = 0.0; }
    }

    /// The housing: `flange.s = s0`.
    pub model Fixed { flange: Flange; param s0(unit = "m") = 0.0; equations { flange.s = s0; } }
}
