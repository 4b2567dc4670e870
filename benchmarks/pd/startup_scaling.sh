#!/bin/bash
# Start-up of large periodic bodies as a user times it: cg-pd on periodic N^3 simple-cubic PMB
# blocks (LAMMPS data files written by LAMMPS, horizon 3.0001 spacings, lj units) for 1 step and
# for STEPS steps, 2 threads, whole processes (/usr/bin/time: wall and CPU = user + sys), REPEAT
# runs of each binary alternating (new, old, new, old, ...). Start-up + output = whole process
# minus the time stepping cg-pd reports. Prints medians per size, the exponent of start-up CPU
# time against nodes (least squares on log-log over the sizes), and the load average.
# Usage: benchmarks/pd/startup_scaling.sh BIN_DIR [OLD_BIN_DIR|-] [OUT=/tmp/cg-pd-startup] [REPEAT=3] [STEPS=40] [SIZES="30 45 60"]
set -euo pipefail
NEW=$(cd "$1" && pwd)
OLD=${2:--}
[ "$OLD" != - ] && OLD=$(cd "$OLD" && pwd)
OUT=${3:-/tmp/cg-pd-startup}
REPEAT=${4:-3}
STEPS=${5:-40}
SIZES=${6:-30 45 60}
mkdir -p "$OUT" && cd "$OUT"
bins="new:$NEW"
[ "$OLD" != - ] && bins="$bins old:$OLD"
: > runs.tsv
for N in $SIZES; do
  if [ ! -f block$N.data ]; then
    cat > in.mk$N <<LMP
units lj
boundary p p p
atom_style peri
atom_modify map array
lattice sc 1.0
region box block 0 $N 0 $N 0 $N
create_box 1 box
create_atoms 1 box
set group all density 1.0
set group all volume 1.0
variable vx atom 0.05*sin(2*PI*y/$N)
velocity all set v_vx 0 0
write_data block$N.data
LMP
    lmp -in in.mk$N -log none -screen none
  fi
  for steps in 1 "$STEPS"; do
    cat > cg$N.$steps.toml <<TOML
units = "lj"
[body]
source = "lammps_data"
file = "block$N.data"
lattice_spacing = 1.0
periodic = "xyz"
[model]
name = "pmb"
c = 1.0
horizon = 3.0001
s00 = 0.05
alpha = 0.25
[run]
dt = 0.01
steps = $steps
thermo_every = $steps
[output]
thermo = "thermo$N.$steps.csv"
TOML
    for r in $(seq "$REPEAT"); do
      for b in $bins; do
        tag=${b%%:*}
        dir=${b#*:}
        OMP_NUM_THREADS=2 /usr/bin/time -f "%e %U %S" -o time.txt "$dir/cg-pd" -c cg$N.$steps.toml -o pd$N.h5 > log.txt 2>&1
        stepping=$(sed -n 's/.* steps in \([0-9.e+-]*\) s (time stepping only.*/\1/p' log.txt)
        read -r wall user sys < time.txt
        printf "%s\t%s\t%s\t%s\t%s\t%s\t%s\n" "$tag" "$N" "$steps" "$wall" "$(echo "$user + $sys" | bc -l)" "$stepping" \
          "$(cut -d' ' -f1 /proc/loadavg)" >> runs.tsv
      done
    done
  done
done
/usr/bin/python3 - runs.tsv <<'PY'
import sys, statistics as st, math, collections
rows = [l.split('\t') for l in open(sys.argv[1]).read().split('\n') if l]
g = collections.defaultdict(list)
for tag, N, steps, wall, cpu, stepping, load in rows:
    g[(tag, int(N), int(steps))].append((float(wall), float(cpu), float(stepping), float(load)))
print("| binary | N^3 nodes | steps | process wall s (median) | process CPU s (median) | stepping wall s (median) | start-up + output wall s | load average |")
print("|---|---|---|---|---|---|---|---|")
for k in sorted(g):
    v = g[k]
    w = st.median(x[0] for x in v); c = st.median(x[1] for x in v); s = st.median(x[2] for x in v)
    print(f"| {k[0]} | {k[1]}^3 = {k[1]**3} | {k[2]} | {w:.2f} | {c:.2f} | {s:.2f} | {w - s:.2f} | {st.median(x[3] for x in v):.1f} |")
for tag in sorted({k[0] for k in g}):
    pts = [(math.log(k[1] ** 3), math.log(st.median(x[1] for x in g[k]))) for k in g if k[0] == tag and k[2] == 1]
    if len(pts) >= 3:
        mx = sum(p[0] for p in pts) / len(pts); my = sum(p[1] for p in pts) / len(pts)
        e = sum((p[0] - mx) * (p[1] - my) for p in pts) / sum((p[0] - mx) ** 2 for p in pts)
        print(f"\n{tag}: 1-step process CPU time ~ nodes^{e:.2f} over {len(pts)} sizes")
PY
