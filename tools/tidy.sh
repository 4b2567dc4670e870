#!/usr/bin/env bash
# clang-tidy (.clang-tidy) over the given C++ files, or every library source when none are given,
# with the compile commands of a configured build (default build/release).
#   tools/tidy.sh [-p BUILD_DIR] [files...]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build/release
if [ "${1:-}" = "-p" ]; then build=$2; shift 2; fi
[ -f "$build/compile_commands.json" ] || { echo "tidy: no $build/compile_commands.json (configure first)" >&2; exit 2; }
CLANG_TIDY=${CLANG_TIDY:-$(command -v clang-tidy-14 || command -v clang-tidy)}
if [ $# -eq 0 ]; then mapfile -t files < <(git ls-files 'libcg/src/*.cpp'); else files=("$@"); fi
"$CLANG_TIDY" -p "$build" --quiet "${files[@]}"
