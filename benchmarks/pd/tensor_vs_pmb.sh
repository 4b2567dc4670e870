#!/bin/bash
# Per-bond rate of the body's linearized bonds (linear_tensor) against PMB on the same bonds:
# a 60^3 simple-cubic block, horizon 3 spacings (2.49e7 directed bonds), 50 NVE steps; pmb on the
# lattice body, linear_tensor on benchmarks/pd/tensor_block.py's body.h5 of the same bonds.
# Loop time (cg-pd's own timer, output excluded), best of REPEAT, 1 and 2 threads.
# Usage: benchmarks/pd/tensor_vs_pmb.sh [BUILD_DIR=build/release] [OUT=/tmp/cg-pd-tensor] [REPEAT=3]
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
CGPD=$(cd "${1:-build/release}" && pwd)/bin/cg-pd
OUT=${2:-/tmp/cg-pd-tensor}
REPEAT=${3:-3}
mkdir -p "$OUT" && cd "$OUT"
[ -f tblock.h5 ] || /usr/bin/python3 "$HERE/tensor_block.py" 60 tblock.h5
cat > pmb.toml <<'TOML'
units = "lj"
[body]
source = "lattice"
spacing = 1.0
region = "block"
lo = [0.0, 0.0, 0.0]
hi = [59.0, 59.0, 59.0]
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
cat > tensor.toml <<'TOML'
units = "lj"
[body]
source = "body_h5"
file = "tblock.h5"
[model]
name = "linear_tensor"
[run]
dt = 0.01
steps = 50
thermo_every = 50
TOML
echo "| model | threads | loop (s), best of $REPEAT | directed-bond updates/s | bytes per bond |"
echo "|---|---|---|---|---|"
for t in 1 2; do
  for m in pmb tensor; do
    best=1e9; line=""
    for r in $(seq "$REPEAT"); do
      err=$(OMP_NUM_THREADS=$t "$CGPD" -c $m.toml -o out.h5 2>&1 >/dev/null)
      s=$(echo "$err" | grep -o "steps in [0-9.]* s" | awk '{print $3}')
      if awk "BEGIN{exit !($s < $best)}"; then best=$s; line=$err; fi
    done
    rate=$(echo "$line" | grep -oE "[0-9.e+]+ directed-bond updates/s" | awk '{print $1}')
    bpb=$(echo "$line" | grep -oE "[0-9.]+ bytes per bond" | awk '{print $1}')
    echo "| $m | $t | $best | $rate | $bpb |"
  done
done
rm -f out.h5
