//! Lumped heat transfer: a [`HeatPort`] carries the temperature `T` (K) and
//! the heat flow `Q_flow` (W) into the component.
//!
//! ```
//! use modia_runtime::library::heat::{FixedTemperature, HeatCapacitor, ThermalConductor};
//! use modia_runtime::{Options, Simulation, model};
//!
//! model! {
//!     /// A rod of 200 J/K heated through 100 W/K from a 393.15 K source.
//!     model Rod {
//!         source: FixedTemperature(T = 393.15);
//!         conductor: ThermalConductor(G = 100.0);
//!         mass: HeatCapacitor(C = 200.0, T(init = 293.15));
//!         connect(source.port, conductor.port_a);
//!         connect(conductor.port_b, mass.port);
//!     }
//! }
//!
//! let sol = Simulation::new(Rod).simulate(0.0, 15.0, &Options::default().rtol(1e-8)).unwrap();
//! let exact = 393.15 - 100.0 * (-7.5f64).exp();
//! assert!((sol.at("mass.T", 15.0).unwrap() - exact).abs() < 1e-6);
//! ```

crate::model! {
    /// A thermal port: temperature `T` and the heat flow `Q_flow` into the component.
    pub connector HeatPort { potential T(unit = "K"); flow Q_flow(unit = "W"); }

    /// A lumped heat capacity: `C * der(T) = port.Q_flow`; set the initial
    /// temperature with `T(init = ..)`.
    pub model HeatCapacitor {
        port: HeatPort;
        param C(unit = "J/K") = 1.0;
        var T(unit = "K");
        equations { T = port.T; C * der(T) = port.Q_flow; }
    }

    /// Conduction without storage: `Q_flow = G * (port_a.T - port_b.T)` from `port_a` to `port_b`.
    pub model ThermalConductor {
        port_a: HeatPort;
        port_b: HeatPort;
        param G(unit = "W/K") = 1.0;
        var Q_flow(unit = "W"), dT(unit = "K");
        equations {
            dT = port_a.T - port_b.T;
            port_a.Q_flow = Q_flow;
            port_b.Q_flow = -Q_flow;
            Q_flow = G * dT;
        }
    }

    /// Convection between a `solid` and a `fluid` with the coefficient
    /// `Gc` (W/K, a signal): `Q_flow = Gc · (solid.T - fluid.T)` from solid to fluid.
    pub model Convection {
        solid: HeatPort;
        fluid: HeatPort;
        Gc: super::blocks::RealSignal;
        var Q_flow(unit = "W"), dT(unit = "K");
        equations {
            dT = solid.T - fluid.T;
            solid.Q_flow = Q_flow;
            fluid.Q_flow = -Q_flow;
            Q_flow = Gc.s * dT;
        }
    }

    /// A temperature from the signal `T` (K): `port.T = T.s`.
    pub model PrescribedTemperature { port: HeatPort; T: super::blocks::RealSignal; equations { port.T = T.s; } }

    /// A fixed heat flow `Q_flow` (W) into the component at `port`.
    pub model FixedHeatFlow { port: HeatPort; param Q_flow(unit = "W") = 1.0; equations { port.Q_flow = -Q_flow; } }

    /// A heat flow from the signal `Q_flow` (W) into the component at `port`.
    pub model PrescribedHeatFlow {
        port: HeatPort;
        Q_flow: super::blocks::RealSignal;
        equations { port.Q_flow = -Q_flow.s; }
    }

    /// The temperature `T = port.T` as a signal (no heat flows into it).
    pub model TemperatureSensor {
        port: HeatPort;
        T: super::blocks::RealSignal;
        equations { T.s = port.T; port.Q_flow = 0.0; }
    }

    /// A fixed temperature: `port.T = T`.
    pub model FixedTemperature { port: HeatPort; param T(unit = "K") = 293.15; equations { port.T = T; } }
}
