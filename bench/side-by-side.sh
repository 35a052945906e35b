#!/usr/bin/env bash
# One run, both codes, the same start state: seepdem's `bench CASE` (1 and 2 threads) and the peers
# (run-peers.sh), then a comparison: throughput, ratio to the best peer configuration, bed height and kinetic
# energy agreement. usage: bench/side-by-side.sh settle3d|settle2d
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
case_="${1:?usage: $0 settle3d|settle2d}"
bin="$root/target/release/seepdem"
[[ -x "$bin" ]] || (cd "$root" && cargo build --release)
work="${BENCH_WORK:-/tmp/seepdem-side-$case_}"
mkdir -p "$work"
out="$work/results.jsonl"
: > "$out"
echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(date -u +%F)" >&2
for t in 1 2; do
  echo "# seepdem bench $case_ --threads $t" >&2
  "$bin" bench "$case_" --json --threads "$t" | python3 -c '
import json,sys; r=json.loads(sys.stdin.read()); r["code"]="seepdem"; r["ranks"]=r["threads"]; print(json.dumps(r))' >> "$out"
done
SEEPDEM="$bin" BENCH_WORK="$work" "$here/run-peers.sh" "$case_" >> "$out"
python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
ours = [r for r in rows if r["code"] == "seepdem"]
peers = [r for r in rows if r["code"] != "seepdem"]
best_peer = max(peers, key=lambda r: r["particle_steps_per_s"])
best_ours = max(ours, key=lambda r: r["particle_steps_per_s"])
print("| code | ranks/threads | particle-steps/s | bed height (m) | KE @3000 (J) | KE @6000 (J) | KE end (J) |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['code']} | {r['ranks']} | {r['particle_steps_per_s']:.3e} | {r['height_m']:.6f} | "
          f"{r['ke_3000']:.5e} | {r['ke_6000']:.5e} | {r['ke_end']:.2e} |")
ratio = best_ours["particle_steps_per_s"] / best_peer["particle_steps_per_s"]
print(f"\nbest seepdem / best peer ({best_peer['code']} x{best_peer['ranks']}): {ratio:.2f}")
for k in ["height_m", "ke_3000", "ke_6000"]:
    d = abs(best_ours[k] - best_peer[k]) / abs(best_peer[k])
    print(f"{k}: relative difference {d:.2e}")
PY
