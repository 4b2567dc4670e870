#!/usr/bin/python3
"""LAMMPS' projectile deck run by lmp and by cg-pd, compared row by row: kinetic energy (LAMMPS'
ke, sum 1/2 rho v^2) and summed damage at every thermo step; the numbers also go to OUT_DIR/summary.json
(for the workflow tests). Usage: compare.py OUT_DIR"""
import csv
import json
import os
import sys

out = sys.argv[1]
lmp = {}
on = False
for line in open(os.path.join(out, "log.lammps")):
    if line.strip().startswith("Step"):
        on = True
        continue
    if line.startswith("Loop time"):
        on = False
    if on:
        f = line.split()
        if len(f) >= 3:
            lmp[int(f[0])] = (float(f[1]), float(f[2]))
cg = {}
with open(os.path.join(out, "thermo.csv")) as f:
    for r in csv.DictReader(f):
        cg[int(r["step"])] = (float(r["lammps_ke"]), float(r["damage_sum"]))
steps = sorted(set(lmp) & set(cg))
ke = max(abs(cg[s][0] - lmp[s][0]) / max(abs(lmp[s][0]), 1e-300) for s in steps)
dmg = max(abs(cg[s][1] - lmp[s][1]) / max(abs(lmp[s][1]), 1.0) for s in steps)
print(f"LAMMPS' examples/peri projectile (peri/pmb, 3487 nodes), {len(steps)} thermo rows to step {steps[-1]}:")
print(f"  kinetic energy: largest relative difference cg-pd vs lmp {ke:.2e}")
print(f"  summed damage:  largest relative difference cg-pd vs lmp {dmg:.2e} (of max(|damage|, 1))")
print(f"  final: lmp ke {lmp[steps[-1]][0]:.10g} damage {lmp[steps[-1]][1]:.6g};  cg-pd ke {cg[steps[-1]][0]:.10g} damage {cg[steps[-1]][1]:.6g}")
numbers = {"rows": len(steps), "last_step": steps[-1], "ke_rel": ke, "damage_rel": dmg,
           "lmp_damage": lmp[steps[-1]][1], "cg_damage": cg[steps[-1]][1]}
with open(os.path.join(out, "summary.json.tmp"), "w") as f:
    json.dump(numbers, f, indent=1)
os.replace(os.path.join(out, "summary.json.tmp"), os.path.join(out, "summary.json"))
