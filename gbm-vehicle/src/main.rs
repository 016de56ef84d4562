//! Runs the vehicle experiment: simulates the reference model on the
//! maneuvers p1..p4 and writes the trajectories as CSV.
//!
//! Usage: `cargo run --release -p gbm-vehicle [-- --out DIR]` (default `out/`).

use gbm_vehicle::Maneuver;
use gbm_vehicle::experiment::{REFERENCE, run, write_csv};
use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = output_dir()?;
    std::fs::create_dir_all(&out)?;
    println!(
        "reference model, Tsit5 at rtol 1e-8, atol 1e-10, saved every 0.05 s; spec §11 in brackets\n"
    );
    println!(
        "{:<4} {:>22} {:>22} {:>22} {:>8} {:>10}",
        "", "x(10) [m]", "y(10) [m]", "psi(10) [rad]", "steps", "time"
    );
    for ((name, maneuver), (_, reference)) in Maneuver::ALL.iter().zip(REFERENCE) {
        let started = Instant::now();
        let sol = run(maneuver, 1e-8, 1e-10, 0.05)?;
        let elapsed = started.elapsed();
        let cell = |signal: &str, k: usize| {
            format!(
                "{:.4} [{}]",
                sol.at(signal, 10.0).unwrap_or(f64::NAN),
                reference.at_10[k]
            )
        };
        println!(
            "{name:<4} {:>22} {:>22} {:>22} {:>8} {:>8.2?}",
            cell("x", 0),
            cell("y", 1),
            cell("psi", 2),
            sol.stats().accepted_steps,
            elapsed
        );
        let path = out.join(format!("{name}.csv"));
        write_csv(
            &sol,
            &mut std::io::BufWriter::new(std::fs::File::create(&path)?),
        )?;
    }
    println!(
        "\ntrajectories written to {}/p1.csv .. p4.csv",
        out.display()
    );
    Ok(())
}

/// The `--out DIR` argument, or `out`.
fn output_dir() -> Result<PathBuf, String> {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("out");
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            other => {
                return Err(format!(
                    "unknown argument `{other}`; usage: gbm-vehicle [--out DIR]"
                ));
            }
        }
    }
    Ok(out)
}
