#!/usr/bin/env bash
# Coupling overhead of the quick coupled tunnel (examples/tunnel-quick.toml) in each seepage backend: the same
# scenario with only fluid.backend changed (embedded with its default schemes, and with schemes = "openfoam";
# restart; files; socket). Prints fluid.coupling_overhead and the exchange time by part from each summary.json.
# Usage: bench/openfoam/overhead.sh [OUT]   (needs target/release/seepdem and openfoam-case/bin/seepdemFoam)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${SEEPDEM:-$root/target/release/seepdem}"
out="${1:-$(mktemp -d /tmp/seepdem-overhead.XXXXXX)}"
mkdir -p "$out"
echo "== machine: $(uname -srm); $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); load: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== date: $(date -u +%Y-%m-%dT%H:%M:%SZ); seepdem: $(cd "$root" && git rev-parse --short HEAD 2>/dev/null || echo '?')"
for b in embedded embedded-openfoam restart files socket; do
  case "$b" in
    embedded) extra="" ;;
    embedded-openfoam) extra='schemes = "openfoam"' ;;
    *) extra="backend = \"$b\"" ;;
  esac
  sed "s/^mode = \"transient\"/mode = \"transient\"\n$extra/" "$root/examples/tunnel-quick.toml" > "$out/$b.toml"
  (cd "$root" && "$bin" run "$out/$b.toml" --out "$out/$b" --quiet)
  python3 - "$out/$b/summary.json" "$b" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); f = s["fluid"]; p = f["exchange_seconds_by_part"]
print(f"{sys.argv[2]:18s} overhead {100*f['coupling_overhead']:5.1f} %  exchanges {f['exchanges']}  "
      f"exchange {f['exchange_seconds']:.2f} s of coupled {f['coupled_seconds']:.2f} s  "
      f"(map {p['map']:.2f}, solve {p['solve']:.2f}, forces {p['forces']:.2f})  cracks {s['cracks_total']}  "
      f"monitor {f['last'][2]}")
PY
done
echo "== load after: $(cut -d' ' -f1-3 /proc/loadavg)"
