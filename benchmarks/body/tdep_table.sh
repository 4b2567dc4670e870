#!/bin/sh
# The finite-temperature comparison table of docs/benchmarks-body.md: the T = 0 body, the
# statistical body, the tdep body and the MD's isothermal constants (C11, C12, C44 and the wave
# moduli A_xyxy, A_xxyy + A_xyyx) for fcc LJ (rho* = 1.0, lj/cut 2.5) at T* = 0.05, 0.1, 0.2 and
# EAM Cu (Cu_u3, a = 3.615 A, GPa) at 150, 300, 600 K, 256 atoms each, plus the tdep body's
# largest dispersion deviation from the MD's star-averaged fluctuation spectrum. The work is
# tests/unit/body/test_tdep.cpp DISABLED_ComparisonTableLj and ...Cu (cg-md, cg-density, cg-body
# as subprocesses; the MD elastic runs in the embedded LAMMPS); about 8 minutes on the shared
# 2-core machine.
# Usage: benchmarks/body/tdep_table.sh [build-dir] [Lj|Cu]   (default: build/release, both);
# prints markdown; exits non-zero (with the test's output on stderr) when a step fails.
set -eu
B=${1:-build/release}
which=${2:-*}
cmake --build "$B" --target test_body cg-md cg-density cg-body >/dev/null
out=$(mktemp)
trap 'rm -f "$out"' EXIT
if ! OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} "$B/tests/test_body" --gtest_also_run_disabled_tests \
  --gtest_filter="body_Tdep.DISABLED_ComparisonTable$which" >"$out" 2>&1; then
  cat "$out" >&2
  exit 1
fi
echo '| crystal | T | body | C11 | C12 | C44 | A_xyxy | A_xxyy + A_xyyx | C11 / C12 / C44 vs MD (%) | waves vs MD (%) |'
echo '|---|---|---|---|---|---|---|---|---|---|'
grep -E '^(\||dispersion )' "$out"
