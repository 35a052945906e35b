#!/bin/sh
# The full-size runs of docs/reproduction.md ("At full size, two packings"), from the repository root, one thread
# per run (two lanes side by side on a 2-core machine took about 2.5 hours in all; each run's time is in its log).
# Packing a is examples/specimen.toml (seed 2026), packing b the same with seed 2027. Every run is bit-identical for
# any thread count. Then: python3 docs/reproduction/full-size/collect.py runs/full > docs/reproduction/full-size.csv
# Packing a's α = 0.7 excavations here run from the saved in-situ state; docs/reproduction.md's table quotes for them
# the runs of docs/reproduction/sweep-full-a.csv, where the in-situ loading and the excavation were one scenario
# (105 cracks for the mean bonding there, 93 from the saved state: the support study's unsupported scheme; both
# reproduced to the bit by the build of 2026-12-17 evening, the difference not yet explained: docs/reproduction.md).
set -e
S=target/release/seepdem
D=docs/reproduction/full-size
cargo build --release
[ -f runs/specimen/summary.json ] || $S run examples/specimen.toml --out runs/specimen --threads 1 --quiet
[ -f runs/specimen-2027/summary.json ] || $S run examples/specimen.toml --set seed=2027 --out runs/specimen-2027 --threads 1 --quiet
insitu() { # packing-specimen, name, bonding, stresses
  $S run $D/insitu.toml --set "start_from=\"$1/checkpoint.bin\"" --set "stage.in-situ.install_bonds.at=\"$3\"" \
    --set "stage.in-situ.servo.stress=$4" --out runs/full/$2 --threads 1 --quiet
}
excavate() { # in-situ name, run name, damping, stresses
  $S run $D/excavate.toml --set "start_from=\"runs/full/$1/checkpoint.bin\"" --set "stage.excavate.local_damping=$3" \
    --set "stage.excavate.servo.stress=$4" --out runs/full/$2 --threads 1 --quiet
}
for p in a b; do
  spec=runs/specimen; [ $p = b ] && spec=runs/specimen-2027
  insitu $spec insitu-$p-mean isotropic-mean "[1e6,3e6]"
  insitu $spec insitu-$p-start start "[1e6,3e6]"
  excavate insitu-$p-mean exc-$p-mean-0.7 0.7 "[1e6,3e6]"
  excavate insitu-$p-mean exc-$p-mean-0.05 0.05 "[1e6,3e6]"
  excavate insitu-$p-start exc-$p-start-0.7 0.7 "[1e6,3e6]"
done
insitu runs/specimen insitu-a-1to1 isotropic-mean "[3e6,3e6]"
excavate insitu-a-1to1 exc-a-1to1 0.7 "[3e6,3e6]"
insitu runs/specimen insitu-a-1to2 isotropic-mean "[1.5e6,3e6]"
excavate insitu-a-1to2 exc-a-1to2 0.7 "[1.5e6,3e6]"
$S study support-timing $D/support.toml --triggers 0,50,100,never --out runs/full/support-a --threads 2 --quiet
sed 's#runs/full/insitu-a-mean#runs/full/insitu-b-mean#' $D/support.toml > runs/full/support-b.toml
$S study support-timing runs/full/support-b.toml --triggers 0,50,100,never --out runs/full/support-b --threads 2 --quiet
