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
    pub model Resistor { extends OnePort; param R(unit = "Ohm") = 1.0; equations { R * i = v; } }

    /// An ideal conductor: `i = G * v`.
    pub model Conductor { extends OnePort; param G(unit = "S") = 1.0; equations { i = G * v; } }

    /// An ideal capacitor: `C * der(v) = i`; set the initial voltage with `v(init = ..)`.
    pub model Capacitor { extends OnePort; param C(unit = "F") = 1.0; equations { C * der(v) = i; } }

    /// An ideal inductor: `L * der(i) = v`; set the initial current with `i(init = ..)`.
    pub model Inductor { extends OnePort; param L(unit = "H") = 1.0; equations { L * der(i) = v; } }

    /// A constant voltage source: `v = V`.
    pub model ConstantVoltage { extends OnePort; param V(unit = "V") = 1.0; equations { v = V; } }

    /// A sine voltage source: `v = offset + V * sin(2π f time + phase)`.
    pub model SineVoltage {
        extends OnePort;
        param V(unit = "V") = 1.0, f(unit = "Hz") = 1.0, phase(unit = "rad") = 0.0;
        param offset(unit = "V") = 0.0;
        equations { v = offset + V * sin(6.283185307179586 * f * time + phase); }
    }

    /// A voltage step: `v = offset` before `startTime`, `offset + V` from then on.
    pub model StepVoltage {
        extends OnePort;
        param V(unit = "V") = 1.0, offset(unit = "V") = 0.0, startTime(unit = "s") = 0.0;
        equations { v = offset + if time < startTime { 0.0 } else { V }; }
    }

    /// A constant current source: `i = I` from `p` to `n` through the source.
    pub model ConstantCurrent { extends OnePort; param I(unit = "A") = 1.0; equations { i = I; } }

    /// The reference potential: `p.v = 0`.
    pub model Ground { p: Pin; equations { p.v = 0.0; } }

    /// A current source driven by the signal `i` (A): the current from `p`
    /// through the source to `n` is `i.s`.
    pub model SignalCurrent {
        p: Pin;
        n: Pin;
        i: super::blocks::RealSignal;
        var v(unit = "V");
        equations { v = p.v - n.v; 0 = p.i + n.i; p.i = i.s; }
    }

    /// The voltage `v = p.v - n.v` as a signal; no current flows into it.
    pub model VoltageSensor {
        p: Pin;
        n: Pin;
        v: super::blocks::RealSignal;
        equations { p.i = 0.0; n.i = 0.0; v.s = p.v - n.v; }
    }

    /// The current `i` from `p` to `n` through the sensor as a signal; no
    /// voltage drops across it.
    pub model CurrentSensor {
        p: Pin;
        n: Pin;
        i: super::blocks::RealSignal;
        equations { p.v = n.v; 0 = p.i + n.i; i.s = p.i; }
    }

    /// The power `(pv.v - nv.v) · i` of the current `i` from `pc` to `nc`
    /// through the sensor and the voltage between `pv` and `nv` (which draw
    /// no current), as Modelica's `PowerSensor`.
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
    pub model EMF {
        extends OnePort;
        flange: super::rotational::Flange;
        param k(unit = "N.m/A") = 1.0;
        var w(unit = "rad/s");
        equations { w = der(flange.phi); v = k * w; flange.tau = -k * i; }
    }

    /// A voltage source driven by the signal `v` (V): the port voltage is `v.s`.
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
