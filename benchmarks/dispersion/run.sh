#!/bin/sh
# Benchmarks of cg-dispersion side by side with what a user would pick instead:
#   1. lattice dynamics, 200-point fcc path, 4000-atom supercell (Cu, EAM Cu_u3, 10x10x10 cells):
#      cg-dispersion (finite displacements through LAMMPS; and analytic) vs phonopy (python3-phonopy,
#      forces of its displaced supercell from the LAMMPS executable `lmp`);
#   2. spectral energy density of a 32,000-atom trajectory with 1001 frames (fcc LJ, 20^3 cells):
#      cg-dispersion (sed source) vs a NumPy SED (h5py + matrix products + numpy.fft).
# Usage: benchmarks/dispersion/run.sh [build-dir] [work-dir] [sed-cells]
#   build-dir default build/release, work-dir default /tmp/cg-dispersion-bench, sed-cells 20.
# Needs /usr/bin/python3 with numpy, h5py, phonopy (tools/install-deps.sh) and /usr/bin/time.
set -eu
B=$(cd "${1:-build/release}" && pwd)
W=${2:-/tmp/cg-dispersion-bench}
CELLS=${3:-20}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$W"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
exec /usr/bin/python3 "$HERE/bench_dispersion.py" --bin "$B/bin" --work "$W" --sed-cells "$CELLS"
