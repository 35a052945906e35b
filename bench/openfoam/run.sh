#!/usr/bin/env bash
# Seconds per coupling interval of the seepage backends embedded, restart, files and socket, side by side in
# one run, on the study's square-with-tunnel mesh at about 10k and 40k cells (coupling/examples/foam_bench.rs
# says what one interval is). Prints the machine, then a markdown table for BENCHMARKS.md.
#   bench/openfoam/run.sh [--cells 10000,40000] [--intervals 10] [--backends embedded,restart,files,socket]
set -euo pipefail
cd "$(dirname "$0")/../.."
openfoam-case/build.sh
cargo build --release -q -p coupling --example foam_bench
echo "date: $(date -u +%Y-%m-%dT%H:%MZ)"
echo "nproc: $(nproc); CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "OpenFOAM: $(dpkg-query -W -f='${Version}' openfoam 2>/dev/null || echo unknown)"
"${CARGO_TARGET_DIR:-target}/release/examples/foam_bench" "$@"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
