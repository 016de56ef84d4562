//! The work of the paper's loss at the fitted weights (rtol 1e-3, [0, 10] s,
//! 232 weights): `iterations` primal solves, or adjoint gradients, inside
//! one function, `measured`, so that an instruction count can be taken of
//! exactly that work, free of the timing noise of a shared machine:
//!
//! ```text
//! cargo build --profile bench -p gbm-vehicle --example adjoint_cost
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind --toggle-collect='adjoint_cost::measured' \
//!     target/release/examples/adjoint_cost adjoint 5
//! ```
//!
//! With one thread the adjoint's primal solve (which otherwise runs beside
//! its taped pass) is counted too: the figure is the whole work.

use gbm_vehicle::grey_box::{checkpoints, fitted_theta, paper_loss, simulation};
use gbm_vehicle::{Maneuver, VehicleReference};
use modia_runtime::{Method, Wrt, solve};
use std::error::Error;
use std::hint::black_box;

/// Runs `f` `iterations` times and returns the sum of its results (so
/// that none of the work can be left out).
#[inline(never)]
fn measured(
    iterations: usize,
    f: &dyn Fn() -> Result<f64, Box<dyn Error>>,
) -> Result<f64, Box<dyn Error>> {
    let mut sum = 0.0;
    for _ in 0..iterations {
        sum += f()?;
    }
    Ok(sum)
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: adjoint_cost <primal|adjoint> <iterations>";
    let [what, iterations] = &args[..] else {
        return Err(usage.into());
    };
    let iterations: usize = iterations
        .parse()
        .map_err(|e| format!("iterations `{iterations}`: {e}; {usage}"))?;
    let maneuver = Maneuver::P1;
    let loss = paper_loss(&maneuver, checkpoints())?;
    let sim = simulation(VehicleReference, &maneuver, &fitted_theta())?;
    let p = sim.parameters();
    let x0 = sim.initial_state(0.0)?;
    let wrt = Wrt::param_range(sim.slot_weights("fxz")?);
    let opts = gbm_vehicle::experiment::options(&maneuver, 1e-3, 1e-6, 0.05).dense(false);
    let prob = sim.problem(0.0, 10.0, &opts)?;
    let primal_opts = opts.clone().saveat(checkpoints());
    let primal = || -> Result<f64, Box<dyn Error>> {
        let traj = solve(
            sim.model(),
            sim.slots(),
            black_box(&p),
            &x0,
            0.0,
            10.0,
            &primal_opts,
        )?;
        Ok(traj.final_state().iter().sum())
    };
    let adjoint = || -> Result<f64, Box<dyn Error>> {
        let g = prob.gradient(&loss, &wrt, Method::Adjoint)?;
        Ok(g.gradient.iter().sum())
    };
    let sum = match what.as_str() {
        "primal" => measured(iterations, &primal)?,
        "adjoint" => measured(iterations, &adjoint)?,
        other => return Err(format!("unknown work `{other}`; {usage}").into()),
    };
    println!("{what} × {iterations}: checksum {sum:e}");
    Ok(())
}
