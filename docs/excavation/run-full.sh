#!/usr/bin/env bash
# The nine study schemes at full size (examples/excavation-1to{1,2,3}-*.toml, ~69,000 discs of Table 1), all from the
# shared specimen runs/specimen (built first when missing). JOBS schemes run side by side with THREADS threads each
# (default 2 × 1 on a 2-core machine); each log line gets a Unix timestamp so the stages can be timed.
# Usage: docs/excavation/run-full.sh [BIN]   (writes runs/<scheme>/ and runs/<scheme>.log)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-target/release/seepdem}"
jobs="${JOBS:-2}"
threads="${THREADS:-1}"
stamp() { while IFS= read -r line; do echo "$(date +%s.%N) $line"; done; }
if [ ! -f runs/specimen/checkpoint.bin ]; then
  "$bin" run examples/specimen.toml --out runs/specimen 2>&1 | stamp > runs/specimen.log
fi
run_one() {
  local f="$1" name
  name="$(basename "$f" .toml)"
  "$bin" run "$f" --out "runs/$name" --threads "$threads" 2>&1 | stamp > "runs/$name.log"
  echo "$name done"
}
export -f run_one stamp
export bin threads
ls examples/excavation-1to1-*.toml examples/excavation-1to2-*.toml examples/excavation-1to3-*.toml |
  xargs -P "$jobs" -I{} bash -c 'run_one {}'
