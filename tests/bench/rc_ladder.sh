#!/usr/bin/env bash
# RC-ladder scaling benchmark (not a test): generates a crate whose model is
# a voltage source driving N sections (R_k in series, C_k to ground) built
# from the standard library, then reports for each N
#   - macro expansion time (rustc -Z time-passes: expand_crate),
#   - build time of the crate (dependencies already built),
#   - simulation time of 0..1 s.
# Usage: tests/bench/rc_ladder.sh [N...]   (default: 10 100 1000)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
work="${LADDER_DIR:-/tmp/rc-ladder}"
export CARGO_TARGET_DIR="$work/target"
mkdir -p "$work/src"
cat > "$work/Cargo.toml" <<TOML
[package]
name = "rc-ladder"
version = "0.1.0"
edition = "2024"
[dependencies]
modia-runtime = { path = "$root/modia-runtime" }
[workspace]
TOML
gen() {
  local n=$1
  {
    echo 'use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};'
    echo 'use modia_runtime::{Model, Options, Simulation, model};'
    echo 'model! { pub model Ladder {'
    echo '  V: ConstantVoltage(V = 1.0); ground: Ground;'
    for k in $(seq 1 "$n"); do echo "  R$k: Resistor(R = 1.0); C$k: Capacitor(C = 1.0);"; done
    echo '  connect(V.n, ground.p); connect(V.p, R1.p);'
    for k in $(seq 1 "$n"); do
      echo "  connect(R$k.n, C$k.p); connect(C$k.n, ground.p);"
      if [ "$k" -lt "$n" ]; then echo "  connect(R$k.n, R$((k + 1)).p);"; fi
    done
    echo '} }'
    echo 'fn main() {'
    echo '  let sim = Simulation::new(Ladder);'
    echo '  let t = std::time::Instant::now();'
    echo '  let sol = sim.simulate(0.0, 1.0, &Options::default()).unwrap();'
    echo '  let dt = t.elapsed();'
    echo "  println!(\"states {} simulation {:.3} ms ({} steps) C1.v(1) = {:.6}\", Ladder::STATES.len(), dt.as_secs_f64() * 1e3, sol.stats().steps, sol.at(\"C1.v\", 1.0).unwrap());"
    echo '}'
  } > "$work/src/main.rs"
}
cd "$work"
gen 1 && cargo build --release -q 2>/dev/null  # dependencies
for n in "${@:-10 100 1000}"; do
  for m in $n; do
    gen "$m"
    touch src/main.rs
    start=$(date +%s.%N)
    expand=$(RUSTC_BOOTSTRAP=1 cargo rustc --release -q -- -Z time-passes 2>&1 | awk '$1=="time:" && $NF=="expand_crate" {gsub(";","",$2); print $2}')
    build=$(echo "$(date +%s.%N) - $start" | bc)
    echo "N=$m: macro expansion ${expand}s, build ${build}s, $(./target/release/rc-ladder)"
  done
done
