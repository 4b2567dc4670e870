#!/usr/bin/env bash
# cg-md overhead against plain LAMMPS on the same commands (docs/benchmarks.md).
# Whole processes, lmp and cg-md alternating; prints the best-of and the median overhead (the
# machine's run-to-run noise is a few percent, comparable with the overhead itself).
# Usage: benchmarks/md/run.sh [build/release/bin] [ranks] [repeats]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../../build/release/bin}
ranks=${2:-1}
repeats=${3:-3}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
launch=""
[ "$ranks" -gt 1 ] && launch="mpirun -np $ranks --oversubscribe"
"$bin/cg-md" -q -c "$here/spec-32k.toml" --print-input -o "$work/plain.h5" > "$work/plain.in"
best() { sort -g | head -1; }
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
t_lmp=(); t_cg=()
for r in $(seq "$repeats"); do
  s=$(date +%s.%N); (cd "$work" && $launch lmp -nocite -log none -screen none -in plain.in); e=$(date +%s.%N)
  t_lmp+=("$(echo "$e - $s" | bc)")
  s=$(date +%s.%N); $launch "$bin/cg-md" -q -c "$here/spec-32k.toml" -o "$work/traj.h5" >/dev/null; e=$(date +%s.%N)
  t_cg+=("$(echo "$e - $s" | bc)")
done
l=$(printf '%s\n' "${t_lmp[@]}" | best); c=$(printf '%s\n' "${t_cg[@]}" | best)
lm=$(printf '%s\n' "${t_lmp[@]}" | median); cm=$(printf '%s\n' "${t_cg[@]}" | median)
size=$(du -m "$work/traj.h5" | cut -f1)
echo "| ranks | lmp best (s) | cg-md best (s) | overhead (best) | lmp median (s) | cg-md median (s) | overhead (median) | trajectory | load |"
echo "|---|---|---|---|---|---|---|---|---|"
printf '| %d | %.2f | %.2f | %+.1f%% | %.2f | %.2f | %+.1f%% | %s MiB | %s |\n' "$ranks" "$l" "$c" \
  "$(echo "($c/$l - 1)*100" | bc -l)" "$lm" "$cm" "$(echo "($cm/$lm - 1)*100" | bc -l)" "$size" \
  "$(cut -d' ' -f1 /proc/loadavg)"
