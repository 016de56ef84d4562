//! The standard component library, written in the modeling language
//! itself: each module is one `model!` block, and its models are used in
//! other blocks and crates by their Rust path, as components
//! (`R: modia_runtime::library::electrical::Resistor(R = 5.0);`) or as
//! bases (`extends Mass;`), or brought into scope with `use`.
//!
//! | module | connector | components |
//! |---|---|---|
//! | [`electrical`] | `Pin` (`v`, `i`) | OnePort, Resistor, Conductor, Capacitor, Inductor, ConstantVoltage, SineVoltage, StepVoltage, SignalVoltage, ConstantCurrent, SignalCurrent, Ground, EMF, Diode, IdealDiode, IdealSwitch (the last two switch at events), VoltageSensor, CurrentSensor, PowerSensor |
//! | [`rotational`] | `Flange` (`phi`, `tau`) | Inertia, Spring, Damper, SpringDamper, IdealGear, Torque, ConstantTorque, SpeedSensor, AngleSensor, TorqueSensor, Friction (stuck/sliding, at events), Fixed |
//! | [`translational`] | `Flange` (`s`, `f`) | Mass, Stop (hard limits, at events), Spring, Damper, SpringDamper, Force, Fixed, PositionSensor, SpeedSensor |
//! | [`heat`] | `HeatPort` (`T`, `Q_flow`) | HeatCapacitor, ThermalConductor, Convection, FixedTemperature, PrescribedTemperature, FixedHeatFlow, PrescribedHeatFlow, TemperatureSensor |
//! | [`blocks`] | `RealSignal` (`s`) | FirstOrder, SecondOrder, Integrator, Derivative, Gain, Constant, Feedback, Add, Product, PI, PID (limits, anti-windup), Limiter (PID and Limiter switch at events), Sine, Step, Ramp, CombiTimeTable (a table inline or from a CSV file, breakpoints as time events) |
//!
//! Each module shows one complete example. Results are read by
//! hierarchical name: `sol["C.v"]`, `sol["R.p.i"]`, `sol["ground.p.i"]`;
//! [`crate::Solution::names`] lists them all (states, algebraic variables,
//! the variables alias elimination removed, then `der(x)` of the states).
//! Parameters of every level are set by hierarchical name too:
//! `Simulation::set("R.R", 2.0)`.

pub mod blocks;
pub mod electrical;
pub mod heat;
pub mod rotational;
pub mod translational;
