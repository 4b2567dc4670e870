#!/bin/bash
# cg-pd vs LAMMPS on LAMMPS' examples/peri projectile decks (PMB and LPS, 3487 nodes, 1000 steps),
# and cg-pd alone on a ~1M-node block (horizon 3 spacings). Writes OUT/results.md.
# Usage: benchmarks/pd/run.sh [BUILD_DIR=build] [OUT=/tmp/cg-pd-bench] [REPEAT=3]
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BUILD=$(cd "${1:-build}" && pwd)
OUT=${2:-/tmp/cg-pd-bench}
REPEAT=${3:-3}
CGPD=$BUILD/bin/cg-pd
EX=/usr/share/lammps/examples/peri
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$OUT" && cd "$OUT"

# The target of the examples, written by LAMMPS itself (same ids and positions for both codes).
cat > in.mk <<'LMP'
units si
boundary s s s
atom_style peri
atom_modify map array
lattice sc 0.0005
region target cylinder y 0.0 0.0 0.0050 -0.0050 0.0 units box
create_box 1 target
create_atoms 1 region target
set group all density 2200
set group all volume 1.25e-10
write_data target.data
LMP
lmp -in in.mk -log none -screen none

for model in pmb lps; do
  # The example deck, unchanged except for what it prints: kinetic energy and summed damage.
  sed -e 's/^thermo .*/compute ke all ke\ncompute dsum all reduce sum c_1\nthermo_style custom step c_ke c_dsum\nthermo_modify format float %.17g\nthermo 100/' \
      "$EX/in.peri.$model" > in.$model
  cp "$HERE/projectile_$model.toml" cg_$model.toml
  sed -i "s|^thermo = .*|thermo = \"thermo_$model.csv\"|" cg_$model.toml
  # Process wall times (start-up, I/O and all) go to wall.*; the codes' own loop timers to the logs.
  for r in $(seq "$REPEAT"); do
    /usr/bin/time -f %e -o wall.lmp.$model.np1.$r lmp -in in.$model -log log.$model.np1.$r -screen none
    /usr/bin/time -f %e -o wall.lmp.$model.np2.$r mpirun -np 2 --oversubscribe lmp -in in.$model -log log.$model.np2.$r -screen none
    for t in 1 2; do
      /usr/bin/time -f %e -o wall.cg.$model.t$t.$r env OMP_NUM_THREADS=$t "$CGPD" -c cg_$model.toml -o pd_$model.h5 2> cg.$model.t$t.$r.err
    done
  done
done

# ~1M nodes, horizon 3 spacings (PMB, lj units), 50 steps of NVE with contact on.
cat > block.toml <<'TOML'
units = "lj"
[body]
source = "lattice"
spacing = 1.0
region = "block"
lo = [0.0, 0.0, 0.0]
hi = [99.0, 99.0, 99.0]
density = 1.0
velocity = [0.01, 0.0, 0.0]
[model]
name = "pmb"
c = 1.0
horizon = 3.0001
[run]
dt = 0.01
steps = 50
thermo_every = 50
TOML
for t in 1 2; do
  /usr/bin/time -v env OMP_NUM_THREADS=$t "$CGPD" -c block.toml -o block.h5 2> block.t$t.err || true
  rm -f block.h5
done
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)" > load.txt
python3 "$HERE/compare.py" "$OUT" "$REPEAT" > results.md
cat results.md
