#!/bin/sh
# The half-resolution runs of docs/reproduction.md ("The readings study" and the tables after it), from the
# repository root: two packings (seed 2026 and 2027), their in-situ states bonded at the seating stress and at the
# isotropic mean, and the sweeps from them (two schemes side by side, one thread each; about 2 minutes a scheme
# on a 2-core machine). Each sweep's table is runs/half/<sweep>/sweep.csv, copied to docs/reproduction/ as named
# below. Every run is bit-identical for any thread count.
set -e
S=target/release/seepdem
D=docs/reproduction/half-size
R=runs/half
cargo build --release
for p in a b; do
  seed=2026; [ $p = b ] && seed=2027
  [ -f $R/specimen-$p/summary.json ] || $S run $D/specimen.toml --set seed=$seed --out $R/specimen-$p --threads 2 --quiet
  for at in mean:isotropic-mean before:start; do
    name=$R/insitu-$p-${at%%:*}
    [ -f $name/summary.json ] || $S run $D/insitu.toml --set "start_from=\"$R/specimen-$p/checkpoint.bin\"" \
      --set "stage.in-situ.install_bonds.at=\"${at#*:}\"" --out $name --threads 2 --quiet
  done
done
both() { echo "$R/insitu-a-$1/checkpoint.bin,$R/insitu-b-$1/checkpoint.bin"; }
sweep() { name=$1; shift; $S study sweep "$@" --out $R/$name --threads 1 --jobs 2; }
# the readings: bonding × damping × relaxation (sweep-2x-a.csv, sweep-2x-b.csv: one packing each)
for p in a b; do
  sweep readings-$p $D/excavate.toml --set "start_from=$R/insitu-$p-before/checkpoint.bin,$R/insitu-$p-mean/checkpoint.bin" \
    --set stage.excavate.local_damping=0.7,0.05 --set stage.excavate.excavate.release_cycles=0,5000
done
# steady against transient, low against high head (sweep-2x-fluid.csv), and without fluid (sweep-2x-dry.csv)
sweep fluid $D/excavate.toml --set "start_from=$(both mean)" --set fluid.mode=steady,transient \
  --set "fluid.boundary.left.head+fluid.boundary.right.head+fluid.boundary.top.head+fluid.boundary.bottom.head=1.0,25.0"
sweep dry $D/excavate-dry.toml --set "start_from=$(both mean)"
# the damage–permeability link's reach: β and the measurement-circle radius (sweep-2x-reach.csv)
sweep reach $D/excavate.toml --set "start_from=$(both mean)" --set fluid.beta=5,20,50 \
  --set fluid.void_fraction.radius=0.002,0.004
# the stress ratios 1:1 and 1:2 (ratios-2x.csv): in-situ states of their own, bonded at their isotropic mean
for r in 1to1:3e6,3e6 1to2:1.5e6,3e6; do
  for p in a b; do
    name=$R/insitu-$p-${r%%:*}
    [ -f $name/summary.json ] || $S run $D/insitu.toml --set "start_from=\"$R/specimen-$p/checkpoint.bin\"" \
      --set "stage.in-situ.servo.stress=[${r#*:}]" --out $name --threads 2 --quiet
    $S run $D/excavate.toml --set "start_from=\"$name/checkpoint.bin\"" --set "stage.excavate.servo.stress=[${r#*:}]" \
      --out $R/exc-$p-${r%%:*} --threads 2 --quiet
  done
done
# the support pressure: 0.1, 0.3 (the examples') and 1 MPa, on at once and at 10 cracks (sweep-2x-support.csv)
sweep support $D/support.toml --set "start_from=$(both mean)" --set support.pressure=1e5,3e5,1e6 \
  --set support.trigger_cracks=0,10
