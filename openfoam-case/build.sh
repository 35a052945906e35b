#!/usr/bin/env bash
# Builds seepdemFoam, the project's persistent seepage solver, against Debian's OpenFOAM v1912
# (`apt-get install openfoam`), following shared/reference/openfoam-v1912.md §2:
#
#   1. a deb-src entry for apt (a copy of the existing Debian entry), `apt-get source openfoam`
#      into a cache directory (SEEPDEM_FOAM_SRC, default ~/.cache/seepdem/openfoam-src);
#   2. the source tree's etc/ aligned with the installed one, its platform lib dir linked to /usr/lib;
#   3. the wmake helpers and the lnInclude header dirs the solver includes;
#   4. wmake of openfoam-case/seepdemFoam into SEEPDEM_FOAM_BIN (default openfoam-case/bin/).
#
# Skipped (exit 0, and it says so) when the binary is newer than every source file of the solver.
# Options: --force (rebuild anyway), --prepare (steps 1-3 only).
# Needs: the openfoam package, dpkg-dev, g++ and make; root (or sudo) only for step 1 the first time.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
src="$here/seepdemFoam"
bindir="${SEEPDEM_FOAM_BIN:-$here/bin}"
exe="$bindir/seepdemFoam"
cache="${SEEPDEM_FOAM_SRC:-${HOME:-/root}/.cache/seepdem/openfoam-src}"
force=0 prepare_only=0
for a in "$@"; do
  case "$a" in
    --force) force=1 ;;
    --prepare) prepare_only=1 ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "build.sh: unknown option $a" >&2; exit 2 ;;
  esac
done

t_start=$SECONDS
stage() { echo "build.sh: [$((SECONDS - t_start)) s] $*"; }

if [ "$force" = 0 ] && [ "$prepare_only" = 0 ] && [ -x "$exe" ] \
   && [ -z "$(find "$src" "$here/build.sh" -type f -newer "$exe" -print -quit)" ]; then
  echo "build.sh: $exe is newer than its sources: nothing to do (--force rebuilds)"
  exit 0
fi

if [ ! -x /usr/bin/laplacianFoam ] || [ ! -d /usr/share/openfoam/etc ]; then
  echo "build.sh: Debian's OpenFOAM is not installed: apt-get install openfoam (v1912 on Debian 12)" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ] && command -v sudo >/dev/null 2>&1; then sudo="sudo"; fi

# ---- 1. the OpenFOAM source tree, the same Debian version as the installed binaries --------------
version="$(dpkg-query -W -f='${Version}' openfoam 2>/dev/null || true)"
upstream="${version%%-*}"                       # 1912.200626
ofsrc="$cache/openfoam-$upstream"
if [ ! -f "$ofsrc/.seepdem-prepared" ]; then
  mkdir -p "$cache"
  if [ ! -d "$ofsrc/src/OpenFOAM" ]; then
    stage "fetching the OpenFOAM $version source package into $cache"
    if ! apt-get source --print-uris openfoam >/dev/null 2>&1 \
       || ! apt-get source --print-uris openfoam 2>/dev/null | grep -q "\.dsc"; then
      # a deb-src entry: the URIs of the existing (non-security) Debian entry, suite bookworm
      srcs=/etc/apt/sources.list.d/debian.sources
      uri="$(awk '/^URIs:/ && $2 !~ /security/ {print $2; exit}' "$srcs" 2>/dev/null || true)"
      suite="$(awk '/^Suites:/ {print $2; exit}' "$srcs" 2>/dev/null || true)"
      if [ -z "$uri" ]; then
        uri="$(awk '$1 == "deb" && $0 !~ /security/ {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)"
        suite="$(awk '$1 == "deb" && $0 !~ /security/ {print $3; exit}' /etc/apt/sources.list 2>/dev/null || true)"
      fi
      if [ -z "$uri" ]; then
        echo "build.sh: no Debian entry in apt's sources to copy into a deb-src entry; add one by hand" >&2
        exit 1
      fi
      stage "enabling Debian source packages ($suite) in apt"
      printf 'Types: deb-src\nURIs: %s\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
        "$uri" "${suite:-bookworm}" | $sudo tee /etc/apt/sources.list.d/seepdem-debian-src.sources >/dev/null
      $sudo apt-get update -q >/dev/null
    fi
    sandbox=(); [ "$(id -u)" = 0 ] && sandbox=(-o APT::Sandbox::User=root)   # no _apt warning as root
    (cd "$cache" && apt-get source -q "${sandbox[@]}" "openfoam=$version" >/dev/null)
  fi
  [ -d "$ofsrc/src/OpenFOAM" ] || { echo "build.sh: apt-get source did not unpack $ofsrc" >&2; exit 1; }
  # ---- 2. etc/ as installed (Debian's foamConfigurePaths edits); libraries from /usr/lib -----------
  for f in CGAL FFTW kahip scotch; do
    cp /usr/share/openfoam/etc/config.sh/$f "$ofsrc/etc/config.sh/$f"
  done
  mkdir -p "$ofsrc/platforms/linux64GccDPInt32Opt"
  ln -sfn /usr/lib "$ofsrc/platforms/linux64GccDPInt32Opt/lib"
fi

# ---- environment (USER must be set: pitfall 7) --------------------------------------------------
export USER="${USER:-$(id -un)}"
set +eu
# shellcheck disable=SC1091
. "$ofsrc/etc/bashrc" >/dev/null 2>&1
set -eu
export FOAM_USER_APPBIN="$bindir" FOAM_USER_LIBBIN="$bindir/lib"

if [ ! -f "$ofsrc/.seepdem-prepared" ]; then
  # ---- 3. wmake helpers and the header dirs seepdemFoam includes --------------------------------
  stage "building the wmake helpers"
  "$ofsrc/wmake/src/Allmake" >/dev/null
  stage "linking the lnInclude header dirs"
  for d in OpenFOAM OSspecific/POSIX finiteVolume meshTools; do
    wmakeLnInclude -u "$ofsrc/src/$d" >/dev/null 2>&1
  done
  touch "$ofsrc/.seepdem-prepared"
fi
if [ "$prepare_only" = 1 ]; then stage "prepared $ofsrc"; exit 0; fi

# ---- 4. the solver ------------------------------------------------------------------------------
stage "wmake seepdemFoam -> $exe"
mkdir -p "$bindir"
build="$(mktemp -d)"
trap 'rm -rf "$build"' EXIT
cp -r "$src"/. "$build"/
(cd "$build" && wmake >"$build/wmake.log" 2>&1) || { tail -40 "$build/wmake.log" >&2; echo "build.sh: wmake failed" >&2; exit 1; }
[ -x "$exe" ] || { tail -20 "$build/wmake.log" >&2; echo "build.sh: wmake wrote no $exe" >&2; exit 1; }
touch "$exe"
stage "built $exe"
