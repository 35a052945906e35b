#!/usr/bin/env bash
# Isolated-contact check of the LAMMPS settings against LIGGGHTS hertz (< 1 s each).
# usage: bench/forcelaw/run.sh [WORKDIR]   (default /tmp/seepdem-forcelaw)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
work="${1:-/tmp/seepdem-forcelaw}"
mkdir -p "$work"; cp "$here"/contacts.data "$here"/in.liggghts "$here"/in.lammps "$work"/
cd "$work"
liggghts -in in.liggghts -log none > liggghts.out 2>&1
lmp -in in.lammps -log none > lammps.out 2>&1
python3 "$here/compare.py" final-liggghts.txt final-lammps.txt
