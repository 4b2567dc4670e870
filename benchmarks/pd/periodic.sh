#!/bin/bash
# Whole processes as a user times them: a periodic N^3 simple-cubic PMB block (horizon 3.0001
# spacings, lj units, from a LAMMPS data file written by LAMMPS) run for STEPS steps by
# `mpirun -np 2 lmp` and by cg-pd on 2 threads, alternating, REPEAT times each; plus cg-pd on the
# same block without periodicity (per-bond rate periodic vs not). Prints a table of medians,
# the kinetic energies at the last step and the load average.
# Usage: benchmarks/pd/periodic.sh [BUILD_DIR=build/release] [OUT=/tmp/cg-pd-periodic] [REPEAT=3] [N=60] [STEPS=40]
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BUILD=$(cd "${1:-build/release}" && pwd)
OUT=${2:-/tmp/cg-pd-periodic}
REPEAT=${3:-3}
N=${4:-60}
STEPS=${5:-40}
CGPD=$BUILD/bin/cg-pd
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$OUT" && cd "$OUT"

# The block, written by LAMMPS: a shear wave v_x = 0.05 sin(2 pi y / N) so the bonds work.
cat > in.mk <<LMP
units lj
boundary p p p
atom_style peri
atom_modify map array
lattice sc 1.0
region box block 0 $N 0 $N 0 $N
create_box 1 box
create_atoms 1 box
set group all density 1.0
set group all volume 1.0
variable vx atom 0.05*sin(2*PI*y/$N)
velocity all set v_vx 0 0
write_data block.data
LMP
[ -f block.data ] || lmp -in in.mk -log none -screen none

cat > in.block <<LMP
units lj
boundary p p p
atom_style peri
atom_modify map array
lattice sc 1.0
read_data block.data
pair_style peri/pmb
pair_coeff * * 1.0 3.0001 0.05 0.25
neighbor 0.3 bin
fix 1 all nve
timestep 0.01
compute ke all ke
thermo_style custom step c_ke
thermo_modify format float %.17g norm no
thermo $STEPS
run $STEPS
LMP

for per in xyz ""; do
  tag=${per:-none}
  cat > cg_$tag.toml <<TOML
units = "lj"
[body]
source = "lammps_data"
file = "block.data"
lattice_spacing = 1.0
periodic = "$per"
[model]
name = "pmb"
c = 1.0
horizon = 3.0001
s00 = 0.05
alpha = 0.25
[run]
dt = 0.01
steps = $STEPS
thermo_every = $STEPS
[output]
thermo = "thermo_$tag.csv"
TOML
done

for r in $(seq "$REPEAT"); do
  /usr/bin/time -f %e -o wall.lmp.$r mpirun -np 2 lmp -in in.block -log log.lmp.$r -screen none
  /usr/bin/time -f %e -o wall.cg.xyz.$r env OMP_NUM_THREADS=2 "$CGPD" -c cg_xyz.toml -o pd_xyz.h5 > out.cg.xyz.$r 2>&1
  /usr/bin/time -f %e -o wall.cg.none.$r env OMP_NUM_THREADS=2 "$CGPD" -c cg_none.toml -o pd_none.h5 > out.cg.none.$r 2>&1
done
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)" > load.txt
/usr/bin/python3 "$HERE/periodic_table.py" "$OUT" "$REPEAT" "$STEPS"
