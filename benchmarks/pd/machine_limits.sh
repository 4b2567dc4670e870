#!/bin/bash
# Read bandwidth and FP64 FMA throughput of this machine on 1 and 2 threads (the roofline the
# bond loop is compared with in docs/benchmarks-pd.md). Needs an AVX-512 CPU (as the kernels
# the comparison is about). Usage: benchmarks/pd/machine_limits.sh [OUT=/tmp/cg-machine-limits]
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
OUT=${1:-/tmp/cg-machine-limits}
mkdir -p "$OUT"
g++ -std=c++20 -O3 -ffast-math -march=native -fopenmp "$HERE/machine_limits.cpp" -o "$OUT/machine_limits"
echo "| threads | read bandwidth (GB/s, 1 GiB array) | FP64 FMA (GFLOP/s) |"
echo "|---|---|---|"
"$OUT/machine_limits"
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
