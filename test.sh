#!/usr/bin/env bash
# The README's second command: everything the tests need, then the tests. On a fresh machine it installs Debian's
# OpenFOAM (v1912), the tools that build the project's persistent solver (dpkg-dev for `apt-get source`, g++,
# make), the two VTK readers the output tests use (python3-vtk9, python3-meshio), ParaView (its pvpython opens a
# run's series with the run folder's view-in-paraview.py; xvfb, a virtual X server to draw its view on) and Gmsh
# (the mesh templates' walk-through) with apt-get when they are missing — saying so, and asking for root (sudo)
# only then —, builds seepdemFoam (openfoam-case/build.sh: skipped when it is up to date), and runs
# `cargo test --release --workspace`.
# Extra arguments go to cargo test. `.ci/run` calls exactly this.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")"
if ! command -v cargo >/dev/null 2>&1; then
  echo "test.sh: cargo is required (the Rust toolchain: https://rustup.rs)" >&2
  exit 1
fi
need=()
command -v blockMesh >/dev/null 2>&1 || need+=(openfoam)
command -v dpkg-source >/dev/null 2>&1 || need+=(dpkg-dev)
command -v g++ >/dev/null 2>&1 || need+=(g++)
command -v make >/dev/null 2>&1 || need+=(make)
# VTK's reader (ParaView's) and meshio read every .vtu back in tests/vtk_readers.rs
readers() { "$1" -c "import vtk, meshio" >/dev/null 2>&1; }
readers python3 || readers /usr/bin/python3 || need+=(python3-vtk9 python3-meshio)
# pvpython is in python3-paraview (paraview alone does not pull it in where apt installs no recommended packages)
command -v pvpython >/dev/null 2>&1 || need+=(paraview python3-paraview)
# a virtual X server: Debian's ParaView draws through X, and the test draws the script's view
command -v xvfb-run >/dev/null 2>&1 || need+=(xvfb xauth)
command -v gmsh >/dev/null 2>&1 || need+=(gmsh)
if [ ${#need[@]} -gt 0 ]; then
  echo "test.sh: installing ${need[*]} with apt-get (the OpenFOAM, ParaView and Gmsh tests and the solver build need them)"
  sudo=()
  if [ "$(id -u)" != 0 ]; then
    command -v sudo >/dev/null 2>&1 || { echo "test.sh: installing needs root: run as root or install sudo" >&2; exit 1; }
    sudo=(sudo)
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -q || true
  "${sudo[@]}" apt-get install -y -q "${need[@]}"
fi
# the persistent solver seepdemFoam (skipped when already built and newer than its sources)
openfoam-case/build.sh
# a missing OpenFOAM, solver, pvpython or gmsh fails their tests
unset SEEPDEM_SKIP_OPENFOAM SEEPDEM_SKIP_PARAVIEW SEEPDEM_SKIP_GMSH
exec cargo test --release --workspace "$@"
