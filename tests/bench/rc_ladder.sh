#!/usr/bin/env bash
# RC-ladder scaling benchmark (not a test). For each N it generates a crate
# whose model is a 1 V source driving N sections (R_k in series, C_k to
# ground) built from the standard library, builds it (dependencies built
# once beforehand, so only the model's crate is timed) and reports
#   - macro expansion time: rustc's `expand_crate` pass (-Z time-passes,
#     enabled on stable through RUSTC_BOOTSTRAP), i.e. the `model!` macro;
#   - the time of the whole build of the crate (wall clock, cargo included);
#   - the lines of the generated code (`Ladder::SOURCE`) and the simulation
#     of 0..1 s (Tsit5, default tolerances, best of 5) in the built binary.
# With MODIA_TIME_PASSES=1 the macro also prints the time of each of its passes.
# With ARRAYS=1 the ladder is written with arrays (`const N`, arrays of
# components and a for-equation: the same model, scalarised by the macro).
# With CHECK=1 the crate is only checked (`cargo rustc --profile check`: no
# code generation, no simulation), which times the macro at sizes whose
# full build takes too long.
#
# Usage: tests/bench/rc_ladder.sh [N...]          (default: 10 100 1000)
#   PROFILE=dev|release (default dev; dependencies and the macro at
#   opt-level 2 in both, the model crate at opt-level 0 in dev, 3 in release
#   without LTO)
#   LADDER_DIR=/tmp/rc-ladder   where the generated crate and its target live
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
work="${LADDER_DIR:-/tmp/rc-ladder}"
profile="${PROFILE:-dev}"
export CARGO_TARGET_DIR="$work/target"
# For -Z time-passes; set for every build, since cargo rebuilds what was
# built without it.
export RUSTC_BOOTSTRAP=1
mkdir -p "$work/src"
cat > "$work/Cargo.toml" <<TOML
[package]
name = "rc-ladder"
version = "0.1.0"
edition = "2024"
publish = false
[dependencies]
modia-runtime = { path = "$root/modia-runtime" }
[workspace]
[profile.dev]
debug = false
[profile.dev.package."*"]
opt-level = 2
[profile.release]
lto = false
# The macro itself optimised, as in dev (cargo builds proc macros at
# opt-level 0 in release unless told).
[profile.release.build-override]
opt-level = 2
TOML

# The model of an N-section ladder written with arrays.
gen_arrays() {
  local n=$1
  cat <<RS
model! { pub model Ladder {
  const N = $n;
  V: ConstantVoltage(V = 1.0); ground: Ground;
  R: [Resistor(R = 1.0); N]; C: [Capacitor(C = 1.0); N];
  equations {
    connect(V.n, ground.p); connect(V.p, R[1].p);
    for k in 1..=N {
      connect(R[k].n, C[k].p); connect(C[k].n, ground.p);
      if k < N { connect(R[k].n, R[k + 1].p); }
    }
  }
} }
RS
}

# The crate of an N-section ladder.
gen() {
  local n=$1
  {
    echo 'use modia_runtime::library::electrical::{Capacitor, ConstantVoltage, Ground, Resistor};'
    echo 'use modia_runtime::{Model, Options, Simulation, model};'
    if [ -n "${ARRAYS:-}" ]; then gen_arrays "$n"; else
    echo 'model! { pub model Ladder {'
    echo '  V: ConstantVoltage(V = 1.0); ground: Ground;'
    for ((k = 1; k <= n; k++)); do echo "  R$k: Resistor(R = 1.0); C$k: Capacitor(C = 1.0);"; done
    echo '  connect(V.n, ground.p); connect(V.p, R1.p);'
    for ((k = 1; k <= n; k++)); do
      echo "  connect(R$k.n, C$k.p); connect(C$k.n, ground.p);"
      if ((k < n)); then echo "  connect(R$k.n, R$((k + 1)).p);"; fi
    done
    echo '} }'
    fi
    cat <<'RS'
fn main() {
    let sim = Simulation::new(Ladder);
    let options = Options::default();
    // Best of several runs of the whole simulation.
    let mut best = f64::INFINITY;
    let mut sol = None;
    for _ in 0..5 {
        let t = std::time::Instant::now();
        let s = sim.simulate(0.0, 1.0, &options).unwrap();
        best = best.min(t.elapsed().as_secs_f64());
        sol = Some(s);
    }
    let sol = sol.unwrap();
    let s = Ladder.structure();
    println!(
        "states {}, equations left {}, aliases {}, generated code {} lines, simulation {:.3} ms ({} steps), C1.v(1) = {:.6}",
        Ladder::STATES.len(),
        s.equations.len(),
        s.aliases.len(),
        Ladder::SOURCE.lines().count(),
        best * 1e3,
        sol.stats().accepted_steps,
        sol.at("C1.v", 1.0).unwrap()
    );
}
RS
  } > "$work/src/main.rs"
  if [ -n "${ARRAYS:-}" ]; then sed -i 's/"C1\.v"/"C[1].v"/' "$work/src/main.rs"; fi
}

flag=()
dir=debug
if [ "$profile" = release ]; then flag=(--release); dir=release; fi
cd "$work"
gen 1
echo "building dependencies ($profile)..."
cargo build "${flag[@]}" -q
echo "profile $profile, $(nproc) cores, $(rustc --version)"
for n in ${@:-10 100 1000}; do
  gen "$n"
  if [ -n "${CHECK:-}" ]; then
    start=$(date +%s.%N)
    log=$(cargo rustc --profile check -q -- -Z time-passes 2>&1)
    check=$(echo "$(date +%s.%N) - $start" | bc)
    expand=$(awk '$1=="time:" && $NF=="expand_crate" {gsub(";","",$2); print $2}' <<<"$log")
    if [ -n "${MODIA_TIME_PASSES:-}" ]; then grep '^modia' <<<"$log" || true; fi
    printf 'N=%s: macro expansion %ss, check %.2fs\n' "$n" "$expand" "$check"
    continue
  fi
  start=$(date +%s.%N)
  log=$(cargo rustc "${flag[@]}" -q -- -Z time-passes 2>&1)
  build=$(echo "$(date +%s.%N) - $start" | bc)
  expand=$(awk '$1=="time:" && $NF=="expand_crate" {gsub(";","",$2); print $2}' <<<"$log")
  llvm=$(awk '$1=="time:" && $NF=="LLVM_passes" {gsub(";","",$2); print $2}' <<<"$log")
  if [ -n "${MODIA_TIME_PASSES:-}" ]; then grep '^modia' <<<"$log" || true; fi
  printf 'N=%s: macro expansion %ss, build %.2fs (LLVM %ss), %s\n' \
    "$n" "$expand" "$build" "${llvm:-?}" "$(./target/$dir/rc-ladder)"
done
