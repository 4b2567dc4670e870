#!/bin/bash
# cg-export bonds at scale: a 32,000-atom fcc LJ crystal as a body (T = 0: 5 bond types; a
# T* = 0.01 snapshot: every bond its own rest length and stiffness), exported as a LAMMPS bonded
# network (1.25 million bonds) and run for 200 NVE steps by `mpirun -np 1|2 lmp` and by cg-pd
# (model pmb_bond, the same physics) on 1 and 2 threads. Prints wall times and LAMMPS' loop times.
# usage: benchmarks/export/run.sh BIN WORKDIR   (BIN: build/release/bin)
set -euo pipefail
BIN=$(realpath "$1"); W=$2
mkdir -p "$W" && cd "$W"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
spec() {  # temperature production_steps
  cat <<T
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
temperature = $1
ensemble = "nve"
timestep = 0.005
equilibration_steps = 0
production_steps = $2
sample_every = $2
seed = 1
T
}
for case in perfect:0.0:1 snapshot:0.01:100; do
  IFS=: read -r name T steps <<< "$case"
  spec "$T" "$steps" > md_$name.toml
  "$BIN/cg-md" -q -c md_$name.toml -o traj_$name.h5
  "$BIN/cg-body" -q traj_$name.h5 --set frame=-1 -o body_$name.h5
  /usr/bin/time -f "$name: cg-export %e s wall, %M KB" "$BIN/cg-export" -q bonds body_$name.h5 --set bonds.dt=0.02 \
    --set bonds.steps=200 --set bonds.dump_every=200 -o net_$name
  grep -m1 "bond types" net_$name/bonds.data
  for np in 1 2; do
    (cd net_$name && /usr/bin/time -f "$name: lmp -np $np %e s wall" mpirun -np $np lmp -in in.bonds -log log.$np -screen none)
    grep "^Loop time" net_$name/log.$np
  done
  cat > pd_$name.toml <<T
units = "lj"
[body]
source = "body_h5"
file = "body_$name.h5"
[model]
name = "pmb_bond"
[run]
dt = 0.02
steps = 200
thermo_every = 200
contact = false
T
  for th in 1 2; do
    OMP_NUM_THREADS=$th /usr/bin/time -f "$name: cg-pd $th thread(s) %e s wall, %M KB" "$BIN/cg-pd" -q -c pd_$name.toml -o pd_$name.h5
  done
done
