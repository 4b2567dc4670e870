#!/bin/sh
# Benchmarks of cg-body / cg-homogenize (benchmarks/body/bench_body.cpp).
# Usage: benchmarks/body/run.sh [build-dir] [name...]   (default: build/release, all benchmarks).
# One thread unless OMP_NUM_THREADS is set; CG_BENCH_TRAJ=traj.h5 adds the thermal-body comparison.
set -eu
B=${1:-build/release}
[ $# -gt 0 ] && shift
cmake --build "$B" --target bench_body >/dev/null
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} "$B/benchmarks/bench_body" "$@" | grep '^bench,'
