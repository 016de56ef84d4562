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
    ///
    /// ```
    /// use modia_runtime::library::heat::{FixedHeatFlow, HeatCapacitor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 10 W into 5 J/K from 300 K: `T = 300 + 2 t`.
    ///     model Use {
    ///         heater: FixedHeatFlow(Q_flow = 10.0); body: HeatCapacitor(C = 5.0, T(init = 300.0));
    ///         connect(heater.port, body.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - 302.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model HeatCapacitor {
        port: HeatPort;
        param C(unit = "J/K") = 1.0;
        var T(unit = "K");
        equations { T = port.T; C * der(T) = port.Q_flow; }
    }

    /// Conduction without storage: `Q_flow = G * (port_a.T - port_b.T)` from `port_a` to `port_b`.
    ///
    /// ```
    /// use modia_runtime::library::heat::{FixedTemperature, HeatCapacitor, ThermalConductor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 J/K cooling through 0.5 W/K to 290 K from 300 K: `T = 290 + 10 e^(-t / 4)`.
    ///     model Use {
    ///         ambient: FixedTemperature(T = 290.0); wall: ThermalConductor(G = 0.5); body: HeatCapacitor(C = 2.0, T(init = 300.0));
    ///         connect(body.port, wall.port_a); connect(wall.port_b, ambient.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - (290.0 + 10.0 * (-0.25f64).exp())).abs() < 1e-8);
    /// assert!((sol.at("wall.Q_flow", 0.0)? - 5.0).abs() < 1e-10);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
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
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, heat::{Convection, FixedTemperature, HeatCapacitor}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 2 J/K cooled by a coefficient of 1 W/K (a signal) in a 290 K fluid:
    ///     /// `T = 290 + 10 e^(-t / 2)`.
    ///     model Use {
    ///         coefficient: Constant(k = 1.0); film: Convection; fluid: FixedTemperature(T = 290.0);
    ///         body: HeatCapacitor(C = 2.0, T(init = 300.0));
    ///         connect(coefficient.y, film.Gc); connect(body.port, film.solid); connect(film.fluid, fluid.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - (290.0 + 10.0 * (-0.5f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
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
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Ramp, heat::{HeatCapacitor, PrescribedTemperature, ThermalConductor}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A body following a source that rises by 1 K/s from 0 K (τ = 1 s):
    ///     /// `T = t - 1 + e^(-t)`.
    ///     model Use {
    ///         ramp: Ramp(height = 10.0, duration = 10.0); source: PrescribedTemperature;
    ///         wall: ThermalConductor(G = 1.0); body: HeatCapacitor(C = 1.0, T(init = 0.0));
    ///         connect(ramp.y, source.T); connect(source.port, wall.port_a); connect(wall.port_b, body.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - (-1.0f64).exp()).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PrescribedTemperature { port: HeatPort; T: super::blocks::RealSignal; equations { port.T = T.s; } }

    /// A fixed heat flow `Q_flow` (W) into the component at `port`.
    ///
    /// ```
    /// use modia_runtime::library::heat::{FixedHeatFlow, HeatCapacitor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// 3 W drawn out of 1 J/K (a negative flow into it) from 300 K: `T = 300 - 3 t`.
    ///     model Use {
    ///         cooler: FixedHeatFlow(Q_flow = -3.0); body: HeatCapacitor(C = 1.0, T(init = 300.0));
    ///         connect(cooler.port, body.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - 297.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model FixedHeatFlow { port: HeatPort; param Q_flow(unit = "W") = 1.0; equations { port.Q_flow = -Q_flow; } }

    /// A heat flow from the signal `Q_flow` (W) into the component at `port`.
    ///
    /// ```
    /// use modia_runtime::library::{blocks::Constant, heat::{HeatCapacitor, PrescribedHeatFlow}};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A 4 W signal into 2 J/K from 300 K: `T = 300 + 2 t`.
    ///     model Use {
    ///         power: Constant(k = 4.0); heater: PrescribedHeatFlow; body: HeatCapacitor(C = 2.0, T(init = 300.0));
    ///         connect(power.y, heater.Q_flow); connect(heater.port, body.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - 302.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model PrescribedHeatFlow {
        port: HeatPort;
        Q_flow: super::blocks::RealSignal;
        equations { port.Q_flow = -Q_flow.s; }
    }

    /// The temperature `T = port.T` as a signal (no heat flows into it).
    ///
    /// ```
    /// use modia_runtime::library::heat::{FixedHeatFlow, HeatCapacitor, TemperatureSensor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// The temperature `300 + 2 t` of a heated body as a signal.
    ///     model Use {
    ///         heater: FixedHeatFlow(Q_flow = 2.0); body: HeatCapacitor(C = 1.0, T(init = 300.0)); sensor: TemperatureSensor;
    ///         connect(heater.port, body.port, sensor.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("sensor.T.s", 1.0)? - 302.0).abs() < 1e-9);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model TemperatureSensor {
        port: HeatPort;
        T: super::blocks::RealSignal;
        equations { T.s = port.T; port.Q_flow = 0.0; }
    }

    /// A fixed temperature: `port.T = T`.
    ///
    /// ```
    /// use modia_runtime::library::heat::{FixedTemperature, HeatCapacitor, ThermalConductor};
    /// use modia_runtime::{Options, Simulation, model};
    ///
    /// model! {
    ///     /// A body at 280 K warming towards 320 K through 1 W/K: `T = 320 - 40 e^(-t)`.
    ///     model Use {
    ///         source: FixedTemperature(T = 320.0); wall: ThermalConductor(G = 1.0); body: HeatCapacitor(C = 1.0, T(init = 280.0));
    ///         connect(source.port, wall.port_a); connect(wall.port_b, body.port);
    ///     }
    /// }
    ///
    /// let sol = Simulation::new(Use).simulate(0.0, 1.0, &Options::default().rtol(1e-10).atol(1e-12))?;
    /// assert!((sol.at("body.T", 1.0)? - (320.0 - 40.0 * (-1.0f64).exp())).abs() < 1e-8);
    /// # Ok::<(), modia_runtime::SimError>(())
    /// ```
    pub model FixedTemperature { port: HeatPort; param T(unit = "K") = 293.15; equations { port.T = T; } }
}
