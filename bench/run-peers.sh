#!/usr/bin/env bash
# Run the peer codes (LIGGGHTS 3.8, LAMMPS 29Sep2021; Debian packages) on a seepdem
# benchmark case and print one JSON line per run on stdout.
#
# usage: bench/run-peers.sh settle3d|settle2d [CONFIG ...]
#   CONFIG = code:ranks, code in {liggghts, lammps}; defaults:
#     settle3d: liggghts:1 liggghts:2
#     settle2d: liggghts:1 liggghts:2 lammps:2
# env: NSTEPS=N        override the step count (default 15000 / 20000; shorter runs
#                      still report ke_3000/ke_6000 when reached, null otherwise)
#      BENCH_WORK=DIR  where the start file, logs and screen output go
#                      (default /tmp/seepdem-bench-CASE)
#      SEEPDEM=PATH    seepdem binary used to write the start state
#      START=python    always use bench/make_start.py
# The start state is written by `seepdem bench CASE --write-data FILE` when seepdem
# is found (SEEPDEM, PATH, or target/release/seepdem) and writes the file, else by
# bench/make_start.py.
# Runs are sequential; progress/diagnostics go to stderr.  ke_* = translational +
# rotational kinetic energy [J]; height_m = 2 x mean particle height (z in 3D, y in 2D).
# loadavg1_* (1-min load average before/after) help spot runs disturbed by other work
# (the run itself adds `ranks` to the "after" value).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"

case_="${1:-}"
case "$case_" in
  settle3d) defsteps=15000; defconf="liggghts:1 liggghts:2" ;;
  settle2d) defsteps=20000; defconf="liggghts:1 liggghts:2 lammps:2" ;;
  *) echo "usage: $0 settle3d|settle2d [code:ranks ...]" >&2; exit 2 ;;
esac
shift
confs="${*:-$defconf}"
nsteps="${NSTEPS:-$defsteps}"
work="${BENCH_WORK:-/tmp/seepdem-bench-$case_}"
mkdir -p "$work"
data="$work/start-$case_.data"

# ---- start state ------------------------------------------------------------
seepdem_bin="${SEEPDEM:-}"
if [[ -z "$seepdem_bin" ]]; then
  if command -v seepdem >/dev/null 2>&1; then seepdem_bin="$(command -v seepdem)"
  elif [[ -x "$root/target/release/seepdem" ]]; then seepdem_bin="$root/target/release/seepdem"
  fi
fi
rm -f "$data"
writer=""
if [[ -n "$seepdem_bin" && "${START:-}" != python ]]; then
  echo "# start state: $seepdem_bin bench $case_ --write-data $data" >&2
  if timeout "${SEEPDEM_TIMEOUT:-300}" "$seepdem_bin" bench "$case_" --write-data "$data" \
       > "$work/seepdem-write-data.txt" 2>&1 && [[ -s "$data" ]]; then
    writer="seepdem"
  else
    echo "# WARNING: seepdem did not write $data (its output: $work/seepdem-write-data.txt);" \
         "falling back to make_start.py" >&2
  fi
fi
if [[ -z "$writer" ]]; then
  echo "# start state: bench/make_start.py $case_ $data" >&2
  python3 "$here/make_start.py" "$case_" "$data"
  writer="make_start.py"
fi

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# ---- runs -------------------------------------------------------------------
for conf in $confs; do
  code="${conf%%:*}"; ranks="${conf##*:}"
  case "$code" in
    liggghts) exe=liggghts; input="$here/liggghts/in.$case_" ;;
    lammps)   exe=lmp;      input="$here/lammps/in.$case_" ;;
    *) echo "unknown code '$code'" >&2; exit 2 ;;
  esac
  if [[ ! -f "$input" ]]; then echo "no input $input" >&2; exit 2; fi
  tag="$code-np$ranks"
  screen="$work/screen-$tag.txt"
  cmd=("$exe" -in "$input" -var data "$data" -var nsteps "$nsteps" -log "$work/log-$tag.txt")
  if [[ "$ranks" != 1 ]]; then cmd=(mpirun -np "$ranks" "${cmd[@]}"); fi
  echo "# run $tag: ${cmd[*]}" >&2
  load0="$(cut -d' ' -f1 /proc/loadavg)"
  ( cd "$work" && "${cmd[@]}" ) > "$screen" 2>&1 || { echo "run $tag failed, see $screen" >&2; tail -20 "$screen" >&2; exit 1; }
  load1="$(cut -d' ' -f1 /proc/loadavg)"
  python3 - "$screen" "$code" "$ranks" "$case_" "$writer" "$load0" "$load1" <<'PY'
import json, re, sys
screen, code, ranks, case, writer, load0, load1 = sys.argv[1:8]
txt = open(screen).read()
m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", txt)
if not m:
    sys.exit("no 'Loop time of' line in " + screen)
loop, nprocs, steps, atoms = float(m.group(1)), int(m.group(2)), int(m.group(3)), int(m.group(4))
ke = {}
for s in re.finditer(r"SEEPDEM_STATE step=(\d+) ke_trans=(\S+) ke_rot=(\S+) ke=(\S+) height=(\S+)", txt):
    ke[int(s.group(1))] = float(s.group(4))
h = re.search(r"SEEPDEM_HEIGHT (\S+)", txt)
kend = re.search(r"SEEPDEM_KE_END (\S+)", txt)
info = re.search(r"SEEPDEM_INFO .*mass_total=(\S+)", txt)
print(json.dumps({
    "code": code, "ranks": nprocs, "case": case, "particles": atoms, "steps": steps,
    "loop_s": loop, "particle_steps_per_s": atoms * steps / loop,
    "height_m": float(h.group(1)) if h else None,
    "ke_3000": ke.get(3000), "ke_6000": ke.get(6000),
    "ke_end": float(kend.group(1)) if kend else None,
    "mass_total_kg": float(info.group(1)) if info else None,
    "start_state": writer,
    "loadavg1_before": float(load0), "loadavg1_after": float(load1),
}))
PY
done
