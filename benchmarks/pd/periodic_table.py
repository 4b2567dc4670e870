"""Table of benchmarks/pd/periodic.sh: medians of the process wall times (lmp on 2 ranks, cg-pd on
2 threads periodic and not), cg-pd's stepping time and directed-bond rate, kinetic energies at the
last step. Usage: periodic_table.py OUT REPEAT STEPS"""
import csv
import glob
import os
import re
import statistics
import sys

out, repeat, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])


def walls(tag):
    return [float(open(os.path.join(out, f"wall.{tag}.{r}")).read().split()[-1]) for r in range(1, repeat + 1)]


def cg_loop(tag):
    secs, rates = [], []
    for r in range(1, repeat + 1):
        text = open(os.path.join(out, f"out.cg.{tag}.{r}")).read()
        m = re.search(r"steps in ([0-9.e+-]+) s .*?: ([0-9.e+-]+) directed-bond updates/s", text)
        if m:
            secs.append(float(m.group(1)))
            rates.append(float(m.group(2)))
    return secs, rates


def lmp_loop():
    loops, ke = [], None
    for r in range(1, repeat + 1):
        text = open(os.path.join(out, f"log.lmp.{r}")).read()
        m = re.search(r"Loop time of ([0-9.e+-]+)", text)
        if m:
            loops.append(float(m.group(1)))
        rows = re.findall(rf"^\s*{steps}\s+([0-9.eE+-]+)\s*$", text, re.M)
        if rows:
            ke = float(rows[-1])
    return loops, ke


def cg_ke(tag):
    with open(os.path.join(out, f"thermo_{tag}.csv")) as f:
        rows = list(csv.DictReader(f))
    return float(rows[-1]["lammps_ke"])


med = statistics.median
lw = walls("lmp")
ll, lke = lmp_loop()
print(f"| code | process wall s (median of {repeat}) | loop s (median) | directed-bond updates/s (loop) | speed-up (wall) |")
print("|---|---|---|---|---|")
print(f"| `mpirun -np 2 lmp` | {med(lw):.2f} | {med(ll):.2f} | | |")
for tag, name in (("xyz", "cg-pd 2 threads, periodic xyz"), ("none", "cg-pd 2 threads, same block not periodic")):
    w = walls(f"cg.{tag}")
    s, rt = cg_loop(tag)
    print(f"| {name} | {med(w):.2f} | {med(s):.2f} | {med(rt):.3g} | {med(lw) / med(w):.1f}x |")
kc = cg_ke("xyz")
print()
print(f"kinetic energy at step {steps}: lmp {lke!r}, cg-pd {kc!r}, relative difference {(kc - lke) / lke:.2e}"
      if lke else "lmp kinetic energy not found")
print(open(os.path.join(out, "load.txt")).read().strip())
