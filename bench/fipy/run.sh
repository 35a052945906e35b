#!/usr/bin/env bash
# Issue 4, Benchmarks: the embedded seepage solver against FiPy on the same 20,480-cell transient tunnel
# problem (25 m head, S_s = 1e-4 1/m, K = 1e-6 m/s, dt = 5 ms, 100 steps). Needs the built release binary
# (target/release/seepdem) and `pip install fipy`.
# Usage: bench/fipy/run.sh [OUT]   (default OUT: a fresh temporary folder)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${SEEPDEM:-$root/target/release/seepdem}"
out="${1:-$(mktemp -d /tmp/seepdem-fipy.XXXXXX)}"
py="${PYTHON:-python3}"
mkdir -p "$out"

echo "== machine: $(uname -srm); $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== date: $(date -u +%Y-%m-%dT%H:%M:%SZ); seepdem: $(cd "$root" && git rev-parse --short HEAD 2>/dev/null || echo '?')"
echo "== seepdem seepage (embedded solver)"
"$bin" seepage "$here/tunnel.toml" --out "$out/seepdem"
echo "== FiPy on seepdem's mesh"
"$py" "$here/fipy_tunnel.py" "$out/seepdem" --save "$out/fipy_heads.npy" > "$out/fipy.json"
cat "$out/fipy.json"
echo "== exact steady reference (t = 0.5 s ≈ 2 L²/D: the transient has settled)"
"$py" "$here/exact_steady.py" "$out/seepdem" "$out/fipy_heads.npy" > "$out/exact.json"
cat "$out/exact.json"
echo "== load after: $(cut -d' ' -f1-3 /proc/loadavg)"
"$py" - "$out" <<'PY'
import json, sys, os
o = sys.argv[1]
s = json.load(open(os.path.join(o, "seepdem", "summary.json")))
f = json.load(open(os.path.join(o, "fipy.json")))
e = json.load(open(os.path.join(o, "exact.json")))
ts, tf = s["solve_seconds_per_step"], f["solve_seconds_per_step"]
print(f"cells {s['cells']}, {s['steps']} steps of {f['dt_s']} s")
print(f"seconds per step: seepdem {ts:.4f}  FiPy {f['fipy_version']} ({f['solver']}) {tf:.4f}")
print(f"ratio FiPy/seepdem: {tf/ts:.2f}x  (target >= 30x)")
print(f"monitor (0.03, 0.05) head at t = 0.5 s: seepdem {s['monitor_heads_m'][0]:.4f} m, "
      f"FiPy {f['monitor_head_m_order1']:.4f} m (nearest centre {f['monitor_head_m_nearest_centre']:.4f}), "
      f"exact steady {e['monitor_head_exact_m']:.4f} m")
print(f"max |h_fipy - h_seepdem| / 25 over cells: {f['max_abs_diff_over_25']:.4f} (rms {f['rms_diff_over_25']:.4f})")
print(f"max |h - h_exact| / 25: seepdem {e['seepdem_max_err_over_25']:.2e}, FiPy {e['fipy_max_err_over_25']:.2e}")
print(f"tunnel inflow: seepdem {s['outflow_m3_per_s']['tunnel']:.5e}, exact {e['tunnel_inflow_exact_m3_per_s_per_m_K1e-6']:.5e} m3/s per m")
PY
echo "== outputs in $out"
