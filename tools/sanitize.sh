#!/bin/bash
# The whole test suite under the sanitizers: the `asan` preset (GCC, address + undefined
# behaviour, every test) and the `tsan` preset (clang with LLVM's OpenMP runtime and its Archer
# tool, so OpenMP's barriers and reductions are visible to ThreadSanitizer; the tests of the
# OpenMP code, the test preset's filter in CMakePresets.json). Prints the build and test times of each.
# Needs clang, libomp-14-dev and libclang-rt-14-dev for tsan (Debian 12).
# Usage: tools/sanitize.sh [asan] [tsan]     (default: both)
set -euo pipefail
SRC=$(cd "$(dirname "$0")/.." && pwd)
cd "$SRC"
presets=${*:-asan tsan}
status=0
for p in $presets; do
  t0=$(date +%s)
  cmake --preset "$p" >/dev/null
  cmake --build --preset "$p"
  t1=$(date +%s)
  ctest --preset "$p" || status=1
  t2=$(date +%s)
  echo "sanitize: $p: build $((t1 - t0)) s, tests $((t2 - t1)) s"
done
exit $status
