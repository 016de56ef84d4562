//! Simulating the reference model on the spec's maneuvers, and the spec's
//! reference figures (§11) to compare against.

use crate::Maneuver;
use crate::components::ComponentVehicle;
use modia_runtime::{Model, Options, SimError, Simulation, Slots, Solution};

/// The simulated span of every maneuver, `[0, 15]` s (spec §8).
pub const SPAN: (f64, f64) = (0.0, 15.0);

/// Figures of the independent reference implementation (spec §11): x, y, ψ
/// at 10 s and at 15 s, as printed there (x, y to 1e-3 m, ψ to 1e-4 rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceFigures {
    /// `[x, y, psi]` at t = 10 s.
    pub at_10: [f64; 3],
    /// `[x, y, psi]` at t = 15 s.
    pub at_15: [f64; 3],
}

/// Spec §11, maneuvers p1..p4 in order.
pub const REFERENCE: [(&str, ReferenceFigures); 4] = [
    (
        "p1",
        ReferenceFigures {
            at_10: [310.787, 4.147, 0.0123],
            at_15: [495.617, 3.934, -0.0021],
        },
    ),
    (
        "p2",
        ReferenceFigures {
            at_10: [328.730, 34.377, 0.0272],
            at_15: [518.266, 8.187, -0.0141],
        },
    ),
    (
        "p3",
        ReferenceFigures {
            at_10: [189.266, 191.610, 0.5527],
            at_15: [335.674, 207.667, -0.3769],
        },
    ),
    (
        "p4",
        ReferenceFigures {
            at_10: [326.457, 5.673, 0.0126],
            at_15: [524.876, 5.328, -0.0028],
        },
    ),
];

/// A simulation of the reference model driving `maneuver`: the vehicle
/// built from components with its normal loads from the physics.
pub fn simulation(maneuver: &Maneuver) -> Result<Simulation<ComponentVehicle>, SimError> {
    let mut sim = Simulation::new(ComponentVehicle);
    configure(&mut sim, maneuver)?;
    Ok(sim)
}

/// Sets the maneuver parameters of a vehicle simulation (with any slots).
pub fn configure<M: Model, S: Slots>(
    sim: &mut Simulation<M, S>,
    maneuver: &Maneuver,
) -> Result<(), SimError> {
    for (name, value) in maneuver_parameters(maneuver) {
        sim.set(name, value)?;
    }
    Ok(())
}

/// The model parameters that select `maneuver`, by name.
pub fn maneuver_parameters(maneuver: &Maneuver) -> [(&'static str, f64); 5] {
    [
        ("delta_max", maneuver.delta_max),
        ("T_turn", maneuver.turn_time),
        ("S_switch", maneuver.switch_time),
        ("O_oncoming", maneuver.oncoming_time),
        ("T_F", maneuver.torque_front),
    ]
}

/// Solver options for `maneuver`: the given tolerances, the steering
/// breakpoints as tstops, and a save point every `dt` seconds.
pub fn options(maneuver: &Maneuver, rtol: f64, atol: f64, dt: f64) -> Options {
    Options::default()
        .rtol(rtol)
        .atol(atol)
        .tstops(maneuver.breakpoints(SPAN.1))
        .saveat_every(dt)
}

/// Simulates the reference model on `maneuver` over [`SPAN`].
pub fn run(maneuver: &Maneuver, rtol: f64, atol: f64, dt: f64) -> Result<Solution, SimError> {
    simulation(maneuver)?.simulate(SPAN.0, SPAN.1, &options(maneuver, rtol, atol, dt))
}
