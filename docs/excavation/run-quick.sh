#!/usr/bin/env bash
# The nine study schemes (examples/excavation-1to{1,2,3}-*.toml) on the quick specimen (discs 5x Table 1's, same
# geometry): the same files with start_from pointed at runs/specimen-quick. Builds that specimen when missing.
# Usage: docs/excavation/run-quick.sh [BIN]   (writes runs/quick-<scheme>/)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-target/release/seepdem}"
[ -f runs/specimen-quick/checkpoint.bin ] || "$bin" run examples/specimen-quick.toml --out runs/specimen-quick --quiet
tmp="$(mktemp -d)"
for f in examples/excavation-1to1-*.toml examples/excavation-1to2-*.toml examples/excavation-1to3-*.toml; do
  name="$(basename "$f" .toml)"
  sed 's#runs/specimen/checkpoint.bin#runs/specimen-quick/checkpoint.bin#' "$f" > "$tmp/$name.toml"
  start=$(date +%s.%N)
  "$bin" run "$tmp/$name.toml" --out "runs/quick-$name" --quiet
  echo "$name: $(python3 -c "print(round($(date +%s.%N) - $start, 1))") s"
done
rm -rf "$tmp"
