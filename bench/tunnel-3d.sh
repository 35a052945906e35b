#!/usr/bin/env bash
# The 3D tunnel segment's cost beside the 2D study's (issue 17): examples/tunnel-3d.toml (about 3,800 bonded
# spheres, the seepage coupled on 512 polyhedra) and examples/tunnel-quick.toml (about 2,800 bonded discs, the
# same section, 1,600 quadrilaterals), REPS alternating repetitions each, THREADS threads. One JSON line per run:
# the particles and cycles, the wall clock per cycle and per particle-cycle for the whole run and for its coupled
# stage, and the coupling overhead (the exchanges' share of the coupled stage's wall clock, by part).
#
#   bench/tunnel-3d.sh [REPS] [THREADS]      (run from the source tree after cargo build --release)
set -euo pipefail
reps=${1:-2}
threads=${2:-2}
bin=${SEEPDEM_BIN:-target/release/seepdem}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for r in $(seq 1 "$reps"); do
  for case in tunnel-3d tunnel-quick; do
    dir="$out/$case-$r"
    "$bin" run "examples/$case.toml" --out "$dir" --threads "$threads" --quiet
    # the coupled stage's cycles: those from the coupling's first exchange on (the time series' exchange count
    # times n_cycle is the same up to the last partial interval)
    jq -c --arg case "$case" --argjson rep "$r" --argjson threads "$threads" '
      . as $s
      | ($s.stages | map(select(.name == "excavate")) | .[0].cycles) as $coupled
      | {case: $case, rep: $rep, threads: $threads, dimension: $s.dimension, particles: $s.particles,
         cycles: $s.cycles, wall_s: $s.wall_clock_s,
         us_per_cycle: (1e6 * $s.wall_clock_s / $s.cycles),
         ns_per_particle_cycle: (1e9 * $s.wall_clock_s / $s.cycles / $s.particles),
         coupled_cycles: $coupled, coupled_s: $s.fluid.coupled_seconds,
         us_per_coupled_cycle: (1e6 * $s.fluid.coupled_seconds / $coupled),
         exchanges: $s.fluid.exchanges,
         ms_per_exchange: (1e3 * $s.fluid.exchange_seconds / $s.fluid.exchanges),
         exchange_parts_ms: ($s.fluid.exchange_seconds_by_part | map_values(1e3 * . / $s.fluid.exchanges)),
         coupling_overhead: $s.fluid.coupling_overhead}' "$dir/summary.json"
  done
done
