#!/bin/bash
# The fcc LJ bodies of issue 11 (a = 1.5496, lj/cut 2.5, 4 x 4 x 4 cells, T = 0): atomistic
# (cg-body on the perfect lattice), homogenized (one node per cell), rescaled to horizon 2a; the
# elastic constants of their bonds, full tensor vs the central projection.
# Usage: benchmarks/pd/body_models.sh [BUILD_DIR=build/release] [OUT=/tmp/cg-body-models]
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=$(cd "${1:-build/release}" && pwd)/bin
OUT=${2:-/tmp/cg-body-models}
mkdir -p "$OUT" && cd "$OUT"
cat > md.toml <<'TOML'
units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
constant = 1.5496
replicate = [4, 4, 4]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
temperature = 0.0
ensemble = "nve"
timestep = 0.005
equilibration_steps = 0
production_steps = 0
sample_every = 1
seed = 1
TOML
"$BIN/cg-md" -q -c md.toml -o traj.h5
"$BIN/cg-body" -q traj.h5 -o atomistic.h5
"$BIN/cg-homogenize" -q atomistic.h5 --set spacing=1.5496 --set weighting.kind=cubic_spline -o homogenized.h5
"$BIN/cg-rescale" -q homogenized.h5 --set horizon=3.0992 -o rescaled.h5
/usr/bin/python3 "$HERE/body_elastic.py" atomistic.h5 homogenized.h5 rescaled.h5
