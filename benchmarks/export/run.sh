#!/bin/bash
# cg-export bonds at scale: a 32,000-atom fcc LJ crystal (T* = 0.01 snapshot, every bond its own
# rest length and stiffness) as a body, exported as a LAMMPS bonded network and run for 200 NVE
# steps by `mpirun -np 1|2 lmp` and by cg-pd (model pmb_bond, the same physics), timed.
# usage: benchmarks/export/run.sh BIN WORKDIR   (BIN: build/release/bin)
set -euo pipefail
BIN=$(realpath "$1"); W=$2
mkdir -p "$W" && cd "$W"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
cat > md.toml <<'T'
units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
constant = 1.5496
replicate = [20, 20, 20]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
temperature = 0.01
ensemble = "nve"
timestep = 0.005
equilibration_steps = 0
production_steps = 100
sample_every = 100
seed = 1
T
"$BIN/cg-md" -q -c md.toml -o traj.h5
"$BIN/cg-body" -q traj.h5 --set frame=-1 -o body.h5
t0=$(date +%s.%N)
"$BIN/cg-export" bonds body.h5 --set bonds.steps=200 --set bonds.dump_every=200 -o net > export.txt
t1=$(date +%s.%N)
echo "cg-export bonds: $(echo "$t1 - $t0" | bc) s"; cat export.txt
ls -l net
DT=$(awk '/^timestep/ {print $2}' net/in.bonds)
for np in 1 2; do
  (cd net && /usr/bin/time -f "%e s wall, %M KB" mpirun -np $np lmp -in in.bonds -log log.$np -screen none) 2>&1 | tail -1 | sed "s/^/lmp -np $np: /"
  grep "^Loop time" net/log.$np
done
cat > pd.toml <<T
units = "lj"
[body]
source = "body_h5"
file = "body.h5"
[model]
name = "pmb_bond"
[run]
dt = $DT
steps = 200
thermo_every = 200
contact = false
T
for th in 1 2; do
  OMP_NUM_THREADS=$th /usr/bin/time -f "%e s wall, %M KB" "$BIN/cg-pd" -q -c pd.toml -o pd.h5 2>&1 | tail -1 | sed "s/^/cg-pd $th thread(s): /"
done
