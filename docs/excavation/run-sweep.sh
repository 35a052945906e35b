#!/usr/bin/env bash
# What stresses make Table 1's quick specimen crack around the tunnel: 1:1, 1:2 and 1:3 schemes at higher
# stresses than the study's (the files are examples/excavation-1to{1,2,3}-*.toml with the servo stresses replaced).
# Usage: docs/excavation/run-sweep.sh [BIN]   (writes runs/sweep-<ratio>-<sx>/)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-target/release/seepdem}"
[ -f runs/specimen-quick/checkpoint.bin ] || "$bin" run examples/specimen-quick.toml --out runs/specimen-quick --quiet
tmp="$(mktemp -d)"
run() { # ratio-name sx sy
  sed -e 's#runs/specimen/checkpoint.bin#runs/specimen-quick/checkpoint.bin#' \
      -e "s#stress = \[1e+06, 3e+06\]#stress = [$2, $3]#" examples/excavation-1to3-1.toml > "$tmp/$1.toml"
  grep -q "stress = \[$2, $3\]" "$tmp/$1.toml"
  start=$(date +%s.%N)
  "$bin" run "$tmp/$1.toml" --out "runs/sweep-$1" --quiet
  echo "$1 (sx $2, sy $3): $(python3 -c "print(round($(date +%s.%N) - $start, 1))") s"
}
run 1to1-6 6e6 6e6
run 1to1-9 9e6 9e6
run 1to2-3 3e6 6e6
run 1to3-2 2e6 6e6
run 1to3-3 3e6 9e6
rm -rf "$tmp"
