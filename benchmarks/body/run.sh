#!/bin/sh
# Benchmarks of cg-body / cg-homogenize (tests/unit/body/bench_body.cpp, disabled gtests).
# Usage: benchmarks/body/run.sh [build-dir]   (default: build). One thread unless OMP_NUM_THREADS is set.
set -eu
B=${1:-build}
cmake --build "$B" --target test_body >/dev/null
OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} "$B/tests/test_body" --gtest_also_run_disabled_tests \
  --gtest_filter='body_Bench.*' | grep '^bench,'
