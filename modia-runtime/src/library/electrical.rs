//! Analog electrical components: a [`Pin`] carries the potential `v` (V)
//! and the current `i` (A) flowing into the component.
//!
//! ```
//! use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     /// A 10 V source charging a 2 F capacitor through 5 Ω.
//!     model Filter {
//!         V: ConstantVoltage(V = 10.0);
//!         R: Resistor(R = 5.0);
//!         C: Capacitor(C = 2.0, v(init = 3.0));
//!         ground: Ground;
//!         connect(V.p, R.p);
//!         connect(R.n, C.p);
//!         connect(C.n, V.n, ground.p);
//!     }
//! }
//!
//! let sol = Simulation::new(Filter).simulate(0.0, 10.0, &Options::default()).unwrap();
//! let exact = 10.0 - 7.0 * (-1.0f64).exp();
//! assert!((sol.final_state()[0] - exact).abs() < 1e-3);
//! assert_eq!(sol["ground.p.v"][0], 0.0);
//! ```

crate::model! {
    /// An electrical port: potential `v` and the current `i` into the component.
    pub connector Pin { potential v(unit = "V"); flow i(unit = "A"); }

    /// Two pins with the voltage `v = p.v - n.v` between them and the
    /// current `i` from `p` through the component to `n`.
    pub partial model OnePort {
        p: Pin;
        n: Pin;
        var v(unit = "V"), i(unit = "A");
        equations {
            v = p.v - n.v;
            0 = p.i + n.i;
            i = p.i;
        }
    }

    /// An ideal resistor: `R * i = v`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 10 V charging 1 F through 5 Ω: the current 2 A at the start.
    ///     model Use {
    ///         V: ConstantVoltage(V = 10.0); R: Resistor(R = 5.0); C: Capacitor(C = 1.0, v(init = 0.0)); ground: Ground;
    ///         connect(V.p, R.p); connect(R.n, C.p); connect(C.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("R.i", 0.0)? - 2.0).abs() < 1e-12);
    /// assert!((sol.at("R.i", 1.0)? - 2.0 * (-0.2f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Resistor { extends OnePort; param R(unit = "Ohm") = 1.0; equations { R * i = v; } }

    /// An ideal conductor: `i = G * v`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Conductor, Ground};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 10 V charging 2 F through 0.1 S: τ = C / G = 20 s.
    ///     model Use {
    ///         V: ConstantVoltage(V = 10.0); G: Conductor(G = 0.1); C: Capacitor(C = 2.0, v(init = 0.0)); ground: Ground;
    ///         connect(V.p, G.p); connect(G.n, C.p); connect(C.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("C.v", 1.0)? - 10.0 * (1.0 - (-0.05f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Conductor { extends OnePort; param G(unit = "S") = 1.0; equations { i = G * v; } }

    /// An ideal capacitor: `C * der(v) = i`; set the initial voltage with `v(init = ..)`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantCurrent, Ground};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 0.5 A into 0.25 F from 1 V: `v = 1 + 2 t`.
    ///     model Use {
    ///         I: ConstantCurrent(I = 0.5); C: Capacitor(C = 0.25, v(init = 1.0)); ground: Ground;
    ///         connect(I.n, C.p); connect(C.n, I.p, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("C.v", 1.0)? - 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Capacitor { extends OnePort; param C(unit = "F") = 1.0; equations { C * der(v) = i; } }

    /// An ideal inductor: `L * der(i) = v`; set the initial current with `i(init = ..)`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{ConstantVoltage, Ground, Inductor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 V across 0.5 H: `i = 4 t`.
    ///     model Use {
    ///         V: ConstantVoltage(V = 2.0); L: Inductor(L = 0.5, i(init = 0.0)); ground: Ground;
    ///         connect(V.p, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("L.i", 1.0)? - 4.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Inductor { extends OnePort; param L(unit = "H") = 1.0; equations { L * der(i) = v; } }

    /// A constant voltage source: `v = V`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{ConstantVoltage, Ground, Inductor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 3 V across 1 H: `i = 3 t`; the source's own current is `-i`.
    ///     model Use {
    ///         V: ConstantVoltage(V = 3.0); L: Inductor(L = 1.0, i(init = 0.0)); ground: Ground;
    ///         connect(V.p, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("V.v", 0.5)? - 3.0).abs() < 1e-12);
    /// assert!((sol.at("V.i", 1.0)? + 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model ConstantVoltage { extends OnePort; param V(unit = "V") = 1.0; equations { v = V; } }

    /// A sine voltage source: `v = offset + V * sin(2π f time + phase)`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Ground, Inductor, SineVoltage};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// `2 sin(2π t)` across 1 H: `i = (1 - cos(2π t)) / π`.
    ///     model Use {
    ///         V: SineVoltage(V = 2.0, f = 1.0); L: Inductor(L = 1.0, i(init = 0.0)); ground: Ground;
    ///         connect(V.p, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// let pi = std::f64::consts::PI;
    /// assert!((sol.at("L.i", 0.3)? - (1.0 - (2.0 * pi * 0.3).cos()) / pi).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SineVoltage {
        extends OnePort;
        param V(unit = "V") = 1.0, f(unit = "Hz") = 1.0, phase(unit = "rad") = 0.0;
        param offset(unit = "V") = 0.0;
        equations { v = offset + V * sin(6.283185307179586 * f * time + phase); }
    }

    /// A voltage step: `v = offset` before `startTime`, `offset + V` from then on.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Ground, Inductor, StepVoltage};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 3 V from 0.5 s across 1 H: `i = 3 (t - 0.5)` after the step.
    ///     model Use {
    ///         V: StepVoltage(V = 3.0, startTime = 0.5); L: Inductor(L = 1.0, i(init = 0.0)); ground: Ground;
    ///         connect(V.p, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert_eq!(sol.at("L.i", 0.4)?, 0.0);
    /// assert!((sol.at("L.i", 1.0)? - 1.5).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model StepVoltage {
        extends OnePort;
        param V(unit = "V") = 1.0, offset(unit = "V") = 0.0, startTime(unit = "s") = 0.0;
        equations { v = offset + if time < startTime { 0.0 } else { V }; }
    }

    /// A constant current source: `i = I` from `p` to `n` through the source.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantCurrent, Ground};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 A into 4 F: `v = t / 2`.
    ///     model Use {
    ///         I: ConstantCurrent(I = 2.0); C: Capacitor(C = 4.0, v(init = 0.0)); ground: Ground;
    ///         connect(I.n, C.p); connect(C.n, I.p, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("C.v", 1.0)? - 0.5).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model ConstantCurrent { extends OnePort; param I(unit = "A") = 1.0; equations { i = I; } }

    /// The reference potential: `p.v = 0`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantCurrent, Ground};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The current that leaves the circuit through the ground is 0.
    ///     model Use {
    ///         I: ConstantCurrent(I = 2.0); C: Capacitor(C = 4.0, v(init = 0.0)); ground: Ground;
    ///         connect(I.n, C.p); connect(C.n, I.p, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert_eq!(sol.at("ground.p.v", 1.0)?, 0.0);
    /// assert!(sol.at("ground.p.i", 1.0)?.abs() < 1e-12);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Ground { p: Pin; equations { p.v = 0.0; } }

    /// A current source driven by the signal `i` (A): the current from `p`
    /// through the source to `n` is `i.s`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, electrical::{Capacitor, Ground, SignalCurrent}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A 1.5 A signal into 0.5 F: `v = 3 t`.
    ///     model Use {
    ///         level: Constant(k = 1.5); I: SignalCurrent; C: Capacitor(C = 0.5, v(init = 0.0)); ground: Ground;
    ///         connect(level.y, I.i); connect(I.n, C.p); connect(C.n, I.p, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("C.v", 1.0)? - 3.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SignalCurrent {
        p: Pin;
        n: Pin;
        i: super::blocks::RealSignal;
        var v(unit = "V");
        equations { v = p.v - n.v; 0 = p.i + n.i; p.i = i.s; }
    }

    /// The voltage `v = p.v - n.v` as a signal; no current flows into it.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantCurrent, Ground, VoltageSensor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The capacitor's voltage `v = 2 t` as a signal.
    ///     model Use {
    ///         I: ConstantCurrent(I = 2.0); C: Capacitor(C = 1.0, v(init = 0.0)); meter: VoltageSensor; ground: Ground;
    ///         connect(I.n, C.p, meter.p); connect(C.n, I.p, meter.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("meter.v.s", 1.0)? - 2.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model VoltageSensor {
        p: Pin;
        n: Pin;
        v: super::blocks::RealSignal;
        equations { p.i = 0.0; n.i = 0.0; v.s = p.v - n.v; }
    }

    /// The current `i` from `p` to `n` through the sensor as a signal; no
    /// voltage drops across it.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, CurrentSensor, Ground, Resistor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The charging current `(10 / 5) e^(-t / 5)` of 1 F through 5 Ω.
    ///     model Use {
    ///         V: ConstantVoltage(V = 10.0); meter: CurrentSensor; R: Resistor(R = 5.0);
    ///         C: Capacitor(C = 1.0, v(init = 0.0)); ground: Ground;
    ///         connect(V.p, meter.p); connect(meter.n, R.p); connect(R.n, C.p); connect(C.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("meter.i.s", 1.0)? - 2.0 * (-0.2f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model CurrentSensor {
        p: Pin;
        n: Pin;
        i: super::blocks::RealSignal;
        equations { p.v = n.v; 0 = p.i + n.i; i.s = p.i; }
    }

    /// The power `(pv.v - nv.v) · i` of the current `i` from `pc` to `nc`
    /// through the sensor and the voltage between `pv` and `nv` (which draw
    /// no current), as Modelica's `PowerSensor`.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, PowerSensor, Resistor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The power `V · i = 10 · 2 e^(-t / 5)` that the source delivers.
    ///     model Use {
    ///         V: ConstantVoltage(V = 10.0); meter: PowerSensor; R: Resistor(R = 5.0);
    ///         C: Capacitor(C = 1.0, v(init = 0.0)); ground: Ground;
    ///         connect(V.p, meter.pc, meter.pv); connect(meter.nc, R.p); connect(R.n, C.p);
    ///         connect(C.n, V.n, meter.nv, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("meter.power.s", 1.0)? - 20.0 * (-0.2f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PowerSensor {
        pc: Pin;
        nc: Pin;
        pv: Pin;
        nv: Pin;
        power: super::blocks::RealSignal;
        equations {
            pc.v = nc.v;
            0 = pc.i + nc.i;
            pv.i = 0.0;
            nv.i = 0.0;
            power.s = (pv.v - nv.v) * pc.i;
        }
    }

    /// The electro-mechanical converter of a DC machine: the back EMF
    /// `v = k · w` with `w = der(flange.phi)`, and the torque `k · i` on the
    /// rotational `flange` (as Modelica's `EMF`, fixed housing).
    ///
    /// ```
    /// use modia_runtime::library::{electrical::{ConstantVoltage, EMF, Ground, Resistor}, rotational::Inertia};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 V through 1 Ω into a machine of k = 0.5 with 0.1 kg·m²:
    ///     /// `w = (V / k)(1 - e^(-k² t / (R J)))`.
    ///     model Use {
    ///         V: ConstantVoltage(V = 1.0); R: Resistor(R = 1.0); emf: EMF(k = 0.5);
    ///         rotor: Inertia(J = 0.1, phi(init = 0.0), w(init = 0.0)); ground: Ground;
    ///         connect(V.p, R.p); connect(R.n, emf.p); connect(emf.n, V.n, ground.p);
    ///         connect(emf.flange, rotor.flange_a);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("rotor.w", 1.0)? - 2.0 * (1.0 - (-2.5f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model EMF {
        extends OnePort;
        flange: super::rotational::Flange;
        param k(unit = "N.m/A") = 1.0;
        var w(unit = "rad/s");
        equations { w = der(flange.phi); v = k * w; flange.tau = -k * i; }
    }

    /// A voltage source driven by the signal `v` (V): the port voltage is `v.s`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, electrical::{Ground, Inductor, SignalVoltage}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A 3 V signal across 1.5 H: `i = 2 t`.
    ///     model Use {
    ///         level: Constant(k = 3.0); V: SignalVoltage; L: Inductor(L = 1.5, i(init = 0.0)); ground: Ground;
    ///         connect(level.y, V.v); connect(V.p, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("L.i", 1.0)? - 2.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model SignalVoltage {
        p: Pin;
        n: Pin;
        v: super::blocks::RealSignal;
        var i(unit = "A");
        equations { v.s = p.v - n.v; 0 = p.i + n.i; i = p.i; }
    }

    /// The exponential diode `i = Ids (e^(v/Vt) − 1) + v/R` (with `R` a
    /// parallel leakage resistance); above `Maxexp · Vt` the exponential
    /// continues as its tangent, so a large forward voltage cannot
    /// overflow. Smooth: it makes no events.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, ConstantCurrent, Diode, Ground};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 1 mA into 1 mF with a diode across it: the voltage settles where the
    ///     /// diode takes the current, `Vt ln(1 + I / Ids)` (with the leakage).
    ///     model Use {
    ///         I: ConstantCurrent(I = 1e-3); C: Capacitor(C = 1e-3, v(init = 0.0)); D: Diode; ground: Ground;
    ///         connect(I.n, C.p, D.p); connect(C.n, I.p, D.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 10.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("D.i", 10.0)? - 1e-3).abs() < 1e-9);
    /// assert!((sol.at("C.v", 10.0)? - 0.04 * (1.0f64 + 1e3).ln()).abs() < 1e-4);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model Diode {
        extends OnePort;
        param Ids(unit = "A") = 1e-6, Vt(unit = "V") = 0.04, Maxexp = 15.0, R(unit = "Ohm") = 1e8;
        equations {
            i = noEvent(if v / Vt > Maxexp {
                Ids * (exp(Maxexp) * (1 + v / Vt - Maxexp) - 1)
            } else {
                Ids * (exp(v / Vt) - 1)
            }) + v / R;
        }
    }

    /// The ideal diode of the Modelica Standard Library: a resistance `Ron`
    /// when conducting, a conductance `Goff` when blocking, with the knee
    /// voltage `Vknee`. On the curve parameter `s` (current when on, voltage
    /// when off): `v = s · (off ? 1 : Ron) + Vknee`, `i = s · (off ? Goff : 1)
    /// + Goff · Vknee` with `off = s < 0`, a state event where it switches.
    ///
    /// ```
    /// use modia_runtime::library::electrical::{Capacitor, Ground, IdealDiode, Resistor, StepVoltage};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A source that steps from -1 V to 1 V at 0.5 s, through the diode and
    ///     /// 1 Ω into 1 F: blocked at first, then charging, `v = 1 - e^(-(t - 0.5))`.
    ///     model Use {
    ///         V: StepVoltage(V = 2.0, offset = -1.0, startTime = 0.5); D: IdealDiode; R: Resistor(R = 1.0);
    ///         C: Capacitor(C = 1.0, v(init = 0.0)); ground: Ground;
    ///         connect(V.p, D.p); connect(D.n, R.p); connect(R.n, C.p); connect(C.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.5, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!(sol.at("C.v", 0.4)?.abs() < 1e-4);
    /// assert!((sol.at("C.v", 1.5)? - (1.0 - (-1.0f64).exp())).abs() < 1e-4);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model IdealDiode {
        extends OnePort;
        param Ron(unit = "Ohm") = 1e-5, Goff(unit = "S") = 1e-5, Vknee(unit = "V") = 0.0;
        var s;
        equations {
            v = s * (if s < 0 { 1.0 } else { Ron }) + Vknee;
            i = s * (if s < 0 { Goff } else { 1.0 }) + Goff * Vknee;
        }
    }

    /// An ideal switch, closed (resistance `Ron`) while the signal
    /// `control` is above 0.5 and open (conductance `Goff`) otherwise, as
    /// Modelica's `IdealClosingSwitch` with a real-valued control; the
    /// control's crossings of 0.5 are state events.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Step, electrical::{Ground, IdealSwitch, Inductor, ConstantVoltage}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A switch that closes at 0.5 s: 1 V across 1 H through it, `i ≈ t - 0.5` after.
    ///     model Use {
    ///         close: Step(height = 1.0, start_time = 0.5); S: IdealSwitch;
    ///         V: ConstantVoltage(V = 1.0); L: Inductor(L = 1.0, i(init = 0.0)); ground: Ground;
    ///         connect(close.y, S.control); connect(V.p, S.p); connect(S.n, L.p); connect(L.n, V.n, ground.p);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-8).solver(modia_runtime::Solver::Rodas4))?;
    /// assert!(sol.at("L.i", 0.4)?.abs() < 1e-4);
    /// assert!((sol.at("L.i", 1.0)? - 0.5).abs() < 1e-4);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model IdealSwitch {
        extends OnePort;
        control: super::blocks::RealSignal;
        param Ron(unit = "Ohm") = 1e-5, Goff(unit = "S") = 1e-5;
        var s;
        equations {
            v = s * (if control.s > 0.5 { Ron } else { 1.0 });
            i = s * (if control.s > 0.5 { 1.0 } else { Goff });
        }
    }
}
