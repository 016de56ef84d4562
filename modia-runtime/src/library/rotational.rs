//! One-dimensional rotational mechanics: a [`Flange`] carries the angle
//! `phi` (rad) and the torque `tau` (N·m) acting on the component.
//!
//! ```
//! use modia_runtime::library::rotational::{Damper, Fixed, Inertia, Spring};
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     /// An inertia on a spring and a damper to the housing.
//!     model Oscillator {
//!         inertia: Inertia(J = 2.0, phi(init = 1.0), w(init = 0.0));
//!         spring: Spring(c = 8.0);
//!         damper: Damper(d = 0.8);
//!         fixed: Fixed;
//!         connect(fixed.flange, spring.flange_a, damper.flange_a);
//!         connect(spring.flange_b, damper.flange_b, inertia.flange_a);
//!     }
//! }
//!
//! let sol = Simulation::new(Oscillator).simulate(0.0, 1.0, &Options::default().rtol(1e-8)).unwrap();
//! // J φ'' + d φ' + c φ = 0: δ = d / 2J = 0.2, ω_d = sqrt(c/J - δ²).
//! let (delta, wd) = (0.2f64, (4.0f64 - 0.04).sqrt());
//! let exact = (-delta).exp() * ((wd).cos() + delta / wd * (wd).sin());
//! assert!((sol.at("inertia.phi", 1.0).unwrap() - exact).abs() < 1e-6);
//! ```

crate::model! {
    /// A rotational port: angle `phi` and the torque `tau` acting on the component.
    pub connector Flange { potential phi(unit = "rad"); flow tau(unit = "N.m"); }

    /// A rigid body rotating with both flanges: `J * der(w) = flange_a.tau + flange_b.tau`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{ConstantTorque, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 N·m on 0.5 kg·m²: `w = 4 t`.
    ///     model Use {
    ///         drive: ConstantTorque(tau_constant = 2.0); J: Inertia(J = 0.5, phi(init = 0.0), w(init = 0.0));
    ///         connect(drive.flange, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.w", 1.0)? - 4.0).abs() < 1e-10);
    /// assert!((sol.at("J.a", 1.0)? - 4.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Inertia {
        flange_a: Flange;
        flange_b: Flange;
        param J(unit = "kg.m2") = 1.0;
        var phi(unit = "rad"), w(unit = "rad/s"), a(unit = "rad/s2");
        equations {
            phi = flange_a.phi;
            phi = flange_b.phi;
            w = der(phi);
            a = der(w);
            J * a = flange_a.tau + flange_b.tau;
        }
    }

    /// Two flanges with the relative angle `phi_rel = flange_b.phi - flange_a.phi`
    /// and the torque `tau` transmitted between them.
    pub partial model Compliant {
        flange_a: Flange;
        flange_b: Flange;
        var phi_rel(unit = "rad"), tau(unit = "N.m");
        equations {
            phi_rel = flange_b.phi - flange_a.phi;
            flange_b.tau = tau;
            flange_a.tau = -tau;
        }
    }

    /// A linear torsion spring: `tau = c * (phi_rel - phi_rel0)`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{Fixed, Inertia, Spring};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 kg·m² on a 4 N·m/rad spring from 1 rad: `phi = cos(2 t)`.
    ///     model Use {
    ///         housing: Fixed; c: Spring(c = 4.0); J: Inertia(J = 1.0, phi(init = 1.0), w(init = 0.0));
    ///         connect(housing.flange, c.flange_a); connect(c.flange_b, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.phi", 1.0)? - 2.0f64.cos()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Spring { extends Compliant; param c(unit = "N.m/rad") = 1.0, phi_rel0(unit = "rad") = 0.0; equations { tau = c * (phi_rel - phi_rel0); } }

    /// A linear damper: `tau = d * w_rel` with the relative angular velocity
    /// `w_rel = der(flange_b.phi) - der(flange_a.phi)`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{Damper, Fixed, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 kg·m² spinning at 1 rad/s against 2 N·m·s/rad: `w = e^(-2 t)`.
    ///     model Use {
    ///         housing: Fixed; d: Damper(d = 2.0); J: Inertia(J = 1.0, phi(init = 0.0), w(init = 1.0));
    ///         connect(housing.flange, d.flange_a); connect(d.flange_b, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.w", 1.0)? - (-2.0f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Damper {
        extends Compliant;
        param d(unit = "N.m.s/rad") = 1.0;
        var w_rel(unit = "rad/s");
        equations { w_rel = der(flange_b.phi) - der(flange_a.phi); tau = d * w_rel; }
    }

    /// A spring and a damper in parallel: `tau = c (phi_rel - phi_rel0) + d w_rel`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{Fixed, Inertia, SpringDamper};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// Critically damped (c = 1, d = 2, J = 1) from 1 rad: `phi = (1 + t) e^(-t)`.
    ///     model Use {
    ///         housing: Fixed; cd: SpringDamper(c = 1.0, d = 2.0); J: Inertia(J = 1.0, phi(init = 1.0), w(init = 0.0));
    ///         connect(housing.flange, cd.flange_a); connect(cd.flange_b, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.phi", 1.0)? - 2.0 * (-1.0f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SpringDamper {
        extends Compliant;
        param c(unit = "N.m/rad") = 1.0, d(unit = "N.m.s/rad") = 1.0, phi_rel0(unit = "rad") = 0.0;
        var w_rel(unit = "rad/s");
        equations {
            w_rel = der(flange_b.phi) - der(flange_a.phi);
            tau = c * (phi_rel - phi_rel0) + d * w_rel;
        }
    }

    /// An ideal gear without inertia: `flange_a.phi = ratio * flange_b.phi`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{ConstantTorque, IdealGear, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 N·m on 1 kg·m² geared 2:1 to 4 kg·m²: the load seen at the motor is
    ///     /// 4 / 2² = 1, so the motor turns at `t / 2` and the load at `t / 4`.
    ///     model Use {
    ///         drive: ConstantTorque(tau_constant = 1.0); motor: Inertia(J = 1.0, phi(init = 0.0), w(init = 0.0));
    ///         gear: IdealGear(ratio = 2.0); load: Inertia(J = 4.0);
    ///         connect(drive.flange, motor.flange_a); connect(motor.flange_b, gear.flange_a); connect(gear.flange_b, load.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("motor.w", 1.0)? - 0.5).abs() < 1e-10);
    /// assert!((sol.at("load.w", 1.0)? - 0.25).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model IdealGear {
        flange_a: Flange;
        flange_b: Flange;
        param ratio = 1.0;
        equations {
            flange_a.phi = ratio * flange_b.phi;
            0 = ratio * flange_a.tau + flange_b.tau;
        }
    }

    /// A torque from the signal `tau` (N·m) driving `flange`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, rotational::{Inertia, Torque}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A 3 N·m signal on 1.5 kg·m²: `w = 2 t`.
    ///     model Use {
    ///         level: Constant(k = 3.0); drive: Torque; J: Inertia(J = 1.5, phi(init = 0.0), w(init = 0.0));
    ///         connect(level.y, drive.tau); connect(drive.flange, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.w", 1.0)? - 2.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Torque {
        flange: Flange;
        tau: super::blocks::RealSignal;
        equations { flange.tau = -tau.s; }
    }

    /// Bearing friction between two rigidly joined flanges: sliding, the
    /// torque `tau_c · sign(w)`; stuck, whatever torque up to `tau_s` (the
    /// static friction, at least `tau_c`) holds the flanges at rest. As
    /// Modelica's friction elements it works on the curve parameter `sa`,
    /// the torque while stuck and the acceleration while sliding, with the
    /// discrete `mode` (`1` forward, `-1` backward, `0` stuck) switched at
    /// events: sliding stops where `w` crosses zero, and a stuck bearing
    /// breaks away where `|sa|` exceeds `tau_s` (in the event iteration, so
    /// a reversal that the holding torque cannot stop continues at once).
    /// `flange_a.tau + flange_b.tau = tau` is the friction torque taken.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{Friction, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 kg·m² at 1 rad/s braked by 0.5 N·m of sliding friction: it stops at
    ///     /// 2 s, after 1 rad, and stays stuck.
    ///     model Use {
    ///         J: Inertia(J = 1.0, phi(init = 0.0), w(init = 1.0)); bearing: Friction(tau_c = 0.5, tau_s = 0.6);
    ///         connect(J.flange_b, bearing.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 3.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.w", 1.0)? - 0.5).abs() < 1e-9);
    /// assert!(sol.at("J.w", 3.0)?.abs() < 1e-9);
    /// assert!((sol.at("J.phi", 3.0)? - 1.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Friction {
        flange_a: Flange;
        flange_b: Flange;
        param tau_c(unit = "N.m") = 1.0, tau_s(unit = "N.m") = 1.0;
        discrete var mode(init = 0.0);
        var phi(unit = "rad"), w(unit = "rad/s"), a(unit = "rad/s2"), tau(unit = "N.m"), sa;
        equations {
            phi = flange_a.phi;
            phi = flange_b.phi;
            w = der(phi);
            a = der(w);
            flange_a.tau + flange_b.tau = tau;
            tau = if mode > 0.5 || mode < -0.5 { mode * tau_c } else { sa };
            a = if mode > 0.5 || mode < -0.5 { sa } else { 0.0 };
            // At the start the direction of `w`; sliding, stuck where `w`
            // reverses; stuck, the direction of a torque beyond `tau_s`.
            when initial() || (w < 0 && mode > 0.5) || (w > 0 && mode < -0.5)
                || ((sa > tau_s || sa < -tau_s) && mode > -0.5 && mode < 0.5) {
                mode = noEvent(if mode > 0.5 || mode < -0.5 {
                    if mode * w < 0 { 0.0 } else { mode }
                } else {
                    if abs(sa) > tau_s { sign(sa) } else { sign(w) }
                });
            }
        }
    }

    /// A constant torque `tau_constant` (N·m) driving `flange`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{ConstantTorque, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 N·m on 2 kg·m² from rest: `phi = t² / 4`.
    ///     model Use {
    ///         drive: ConstantTorque(tau_constant = 1.0); J: Inertia(J = 2.0, phi(init = 0.0), w(init = 0.0));
    ///         connect(drive.flange, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.phi", 1.0)? - 0.25).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model ConstantTorque { flange: Flange; param tau_constant(unit = "N.m") = 1.0; equations { flange.tau = -tau_constant; } }

    /// The angle `phi = flange.phi` as a signal (no torque on the flange).
    ///
    /// ```
    /// use modia_runtime::library::rotational::{AngleSensor, Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The angle `phi = 1 + 2 t` of a free inertia as a signal.
    ///     model Use {
    ///         J: Inertia(J = 1.0, phi(init = 1.0), w(init = 2.0)); sensor: AngleSensor;
    ///         connect(J.flange_b, sensor.flange);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.phi.s", 1.0)? - 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model AngleSensor {
        flange: Flange;
        phi: super::blocks::RealSignal;
        equations { phi.s = flange.phi; flange.tau = 0.0; }
    }

    /// The torque between the two flanges, `tau = flange_a.tau` (as
    /// Modelica's `TorqueSensor`), as a signal; the flanges move together.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{ConstantTorque, Inertia, TorqueSensor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The 2 N·m that a source passes through the sensor to an inertia.
    ///     model Use {
    ///         drive: ConstantTorque(tau_constant = 2.0); sensor: TorqueSensor; J: Inertia(J = 1.0, phi(init = 0.0), w(init = 0.0));
    ///         connect(drive.flange, sensor.flange_a); connect(sensor.flange_b, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.tau.s", 1.0)? - 2.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model TorqueSensor {
        flange_a: Flange;
        flange_b: Flange;
        tau: super::blocks::RealSignal;
        equations { flange_a.phi = flange_b.phi; 0 = flange_a.tau + flange_b.tau; tau.s = flange_a.tau; }
    }

    /// The angular velocity `w = der(flange.phi)` of `flange` as a signal
    /// (no torque on the flange).
    ///
    /// ```
    /// use modia_runtime::library::rotational::{ConstantTorque, Inertia, SpeedSensor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The speed `w = t` of 1 kg·m² under 1 N·m as a signal.
    ///     model Use {
    ///         drive: ConstantTorque(tau_constant = 1.0); J: Inertia(J = 1.0, phi(init = 0.0), w(init = 0.0)); sensor: SpeedSensor;
    ///         connect(drive.flange, J.flange_a); connect(J.flange_b, sensor.flange);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.w.s", 1.0)? - 1.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SpeedSensor {
        flange: Flange;
        w: super::blocks::RealSignal;
        equations { w.s = der(flange.phi); flange.tau = 0.0; }
    }

    /// The housing: `flange.phi = phi0`.
    ///
    /// ```
    /// use modia_runtime::library::rotational::{Fixed, Inertia, Spring};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A housing at 0.3 rad: the inertia swings about it, `phi = 0.3 + 0.7 cos(t)`.
    ///     model Use {
    ///         housing: Fixed(phi0 = 0.3); c: Spring(c = 1.0); J: Inertia(J = 1.0, phi(init = 1.0), w(init = 0.0));
    ///         connect(housing.flange, c.flange_a); connect(c.flange_b, J.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("J.phi", 1.0)? - (0.3 + 0.7 * 1.0f64.cos())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Fixed { flange: Flange; param phi0(unit = "rad") = 0.0; equations { flange.phi = phi0; } }
}
