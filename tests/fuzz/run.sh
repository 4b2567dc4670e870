#!/bin/bash
# Fuzzes the readers of files other programs write (tests/fuzz/fuzz_*.cpp) with libFuzzer and
# address + undefined-behaviour sanitizers: builds the `fuzz` preset (clang), runs each target
# for SECONDS (default 600), one after the other, from the seed corpus tests/fuzz/corpus/<target>, then merges what
# it found into that corpus (minimized: only inputs that add coverage). Findings (crash-*,
# leak-*, timeout-*, oom-*) are left in OUT/<target>/ and listed; the exit status is 1 if any.
# The suite replays the corpus (ctest -R Fuzz.Replay) with the normal build.
# Needs clang and its runtime (Debian 12: apt-get install clang libclang-rt-14-dev).
# Usage: tests/fuzz/run.sh [SECONDS=600] [OUT=/tmp/cg-fuzz] [TARGETS="dump data config"] [JOBS=1]
set -euo pipefail
SRC=$(cd "$(dirname "$0")/../.." && pwd)
SECONDS_EACH=${1:-600}
OUT=${2:-/tmp/cg-fuzz}
TARGETS=${3:-"dump data config"}
JOBS=${4:-1}
cd "$SRC"
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz --target fuzz_dump fuzz_data fuzz_config
mkdir -p "$OUT"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
par=()  # libFuzzer's -jobs mode writes each job's log to fuzz-<n>.log instead of stdout
if [ "$JOBS" -gt 1 ]; then par=(-jobs="$JOBS" -workers="$JOBS"); fi
status=0
for t in $TARGETS; do  # one target at a time (a shared machine)
  mkdir -p "$OUT/$t/new"
  ( cd "$OUT/$t" && "$SRC/build/fuzz/tests/fuzz/fuzz_$t" -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -timeout=10 \
      -max_len=65536 "${par[@]}" -print_final_stats=1 new "$SRC/tests/fuzz/corpus/$t" > "$OUT/$t/log.txt" 2>&1 ) ||
    status=1
done
for t in $TARGETS; do
  echo "== fuzz_$t: $(grep -E 'stat::number_of_executed_units|#[0-9]+.*DONE' "$OUT/$t/log.txt" | tail -2 | tr '\n' ' ')"
  ls "$OUT/$t" | grep -E '^(crash|leak|timeout|oom|slow-unit)-' && status=1 || true
  "$SRC/build/fuzz/tests/fuzz/fuzz_$t" -merge=1 "$SRC/tests/fuzz/corpus/$t" "$OUT/$t/new" > "$OUT/$t/merge.txt" 2>&1 || true
done
exit $status
