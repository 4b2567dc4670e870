"""Compares the homogenized body's spherical indentation with the atoms' (indent.py sets both up).
indent_compare.py IND "CELLS" R K "DEPTHS": reads IND/atomsD/{force.txt, traj.h5, density.h5} and
IND/bodyD/{thermo.csv, stress.h5} (and IND/atbodyD/, the atomistic body, when there) for every depth D
and D = 0; prints the summary, writes IND/summary.json and
the figures IND/indent_force_depth.png and IND/indent_stress_fields.png (also copied to docs/figures/
when IND is this folder's own out/indent: a reduced test run leaves the documented figures alone).
  force: the z force on the indenter (LAMMPS f_ID[3]; cg-pd's indenter_fz), at each depth; the atoms'
    also recomputed here from their relaxed positions, K sum (R - r)^2 (z - c_z)/r, as a check of
    what LAMMPS printed;
  fields: the symmetric stress of the indentation (each depth's minus the same source's relaxed
    slab, depth 0, whose surface stress differs between the sources), the atoms' Hardy stress
    (cg-density, quartic kernel R = a on the body's grid of a/2, analytic kernel values) and the
    body's nu on the same points, and the norm of their difference over the material's grid points
    relative to the atoms' norm, ||nu - sigma||_2 / ||sigma||_2 (all six components, and zz alone),
    at every depth; with the atomistic body (IND/atbodyD) also its nu against the atoms' (the
    reference vs current frame, nothing coarse-grained) and against the body's (the coarse-graining
    alone). Drawn: the first depth beyond three node spacings."""
import csv
import json
import os
import shutil
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

A = 1.5496
IND = sys.argv[1]
CELLS = [int(v) for v in sys.argv[2].split()]
R, K = float(sys.argv[3]), float(sys.argv[4])
DEPTHS = sorted(float(d) for d in sys.argv[5].split())
NAMES = {d: sys.argv[5].split()[i] for i, d in enumerate(float(v) for v in sys.argv[5].split())}
H = A  # the body's node spacing
ZS = (CELLS[2] - 0.25) * A
CENTER_XY = (CELLS[0] * A / 2, CELLS[1] * A / 2)


def atoms_force(d):
    with open(f"{IND}/atoms{NAMES[d]}/force.txt") as f:
        vals = [float(v) for v in f.read().split()]
    if len(vals) != 5 or abs(vals[0] - d) > 1e-12:
        raise SystemExit(f"{IND}/atoms{NAMES[d]}/force.txt: expected 'depth fx fy fz energy'")
    return vals[3], vals[4]


def recomputed_force(d):
    with open(f"{IND}/atoms{NAMES[d]}/traj.h5", "rb") as fh:
        with h5py.File(fh, "r") as f:
            x = f["particles/all/position/value"][-1]
    c = np.array([CENTER_XY[0], CENTER_XY[1], ZS + R - d])
    dx = x - c
    r = np.linalg.norm(dx, axis=1)
    inside = r < R
    return float(-(K * (R - r[inside])**2 * dx[inside, 2] / r[inside]).sum())


def body_force(d, kind="body"):
    with open(f"{IND}/{kind}{NAMES[d]}/thermo.csv") as f:
        rows = list(csv.DictReader(f))
    return float(rows[-1]["indenter_fz"]), float(rows[-1]["indenter_energy"])


def stress(path, nz):
    with h5py.File(path, "r") as f:
        s = f["fields/stress"][...]
        pts = f["grid/points"][...]
    return s[:, :, :nz, :], pts[:, :, :nz, :]


ATOMISTIC = all(os.path.exists(f"{IND}/atbody{NAMES[d]}/thermo.csv") for d in DEPTHS)
rows = []
for d in DEPTHS:
    fa, ea = atoms_force(d)
    fb, eb = body_force(d)
    rows.append({"depth": d, "depth_over_h": d / H, "atoms_force": fa, "atoms_force_recomputed": recomputed_force(d),
                 "body_force": fb, "atoms_energy": ea, "body_energy": eb, "relative_difference": (fb - fa) / fa})
    if ATOMISTIC:
        fab, _ = body_force(d, "atbody")
        rows[-1].update({"atomistic_body_force": fab, "atomistic_relative_difference": (fab - fa) / fa})
deep = [r for r in rows if r["depth"] > 3 * H + 1e-12]
worst = max((abs(r["relative_difference"]) for r in deep), default=float("nan"))
recheck = max(abs(r["atoms_force_recomputed"] - r["atoms_force"]) / abs(r["atoms_force"]) for r in rows)

nz = 2 * CELLS[2]
NAMES[0.0] = "0"
rel = lambda u, v: float(np.linalg.norm(u - v) / np.linalg.norm(v))
atoms0, pts = stress(f"{IND}/atoms0/density.h5", nz)
body0, pts0 = stress(f"{IND}/body0/stress.h5", nz)
if atoms0.shape != body0.shape or np.abs(pts - pts0).max() > 1e-9:
    raise SystemExit("indent_compare.py: the atoms' and the body's stress grids differ")


def fields(d):
    """The indentation's stress (the depth's minus the relaxed slab's) of atoms, body, atomistic body."""
    sa = stress(f"{IND}/atoms{NAMES[d]}/density.h5", nz)[0] - atoms0
    sb = stress(f"{IND}/body{NAMES[d]}/stress.h5", nz)[0] - body0
    sab = stress(f"{IND}/atbody{NAMES[d]}/stress.h5", nz)[0] - stress(f"{IND}/atbody0/stress.h5", nz)[0] \
        if ATOMISTIC else None
    return sa, sb, sab


# the relaxed slabs' own stress (surface stress) against each other
surface_difference = rel(body0, atoms0)
for r in rows:
    sa, sb, sab = fields(r["depth"])
    r["field_difference"], r["field_difference_zz"] = rel(sb, sa), rel(sb[..., 2], sa[..., 2])
    if ATOMISTIC:
        r["atomistic_field_difference"] = rel(sab, sa)  # the atoms' own bonds' nu against their Hardy stress
        r["body_vs_atomistic_field_difference"] = rel(sb, sab)  # the coarse-graining alone (both nu)
# the fields drawn: the first depth beyond three node spacings (else the deepest)
d_field = deep[0]["depth"] if deep else DEPTHS[-1]
sa, sb, _ = fields(d_field)
diff_all, diff_zz = rel(sb, sa), rel(sb[..., 2], sa[..., 2])

print(f"Spherical indentation of an fcc LJ slab ({CELLS[0]} x {CELLS[1]} x {CELLS[2]} cells, {4 * np.prod(CELLS)} atoms), "
      f"R = {R:g}, K = {K:g}; body: homogenized, node spacing h = a = {H}")
print("force on the indenter F_z (atoms: LAMMPS minimize; body: cg-pd FIRE)")
print(f"{'depth':>7} {'d/h':>6} {'atoms':>12} {'body':>12} {'body/atoms-1':>13}" +
      (f" {'atomistic body':>15} {'its /atoms-1':>13}" if ATOMISTIC else ""))
for r in rows:
    print(f"{r['depth']:>7.3f} {r['depth_over_h']:>6.2f} {r['atoms_force']:>12.6g} {r['body_force']:>12.6g} "
          f"{r['relative_difference']:>+13.4f}" +
          (f" {r['atomistic_body_force']:>15.6g} {r['atomistic_relative_difference']:>+13.2e}" if ATOMISTIC else ""))
print(f"largest |body/atoms - 1| beyond three node spacings (d > {3 * H:.3f}): {worst:.4f} "
      f"({'within' if worst <= 0.05 else 'OUTSIDE'} 5 %)")
if ATOMISTIC:
    print(f"atomistic body (the atoms' own bonds): largest |body/atoms - 1| over all depths "
          f"{max(abs(r['atomistic_relative_difference']) for r in rows):.2e}")
print(f"atoms' force recomputed from their positions vs LAMMPS' f_ID[3]: largest relative difference {recheck:.2e}")
print(f"relaxed slabs (depth 0, the surface stress): ||nu - sigma_Hardy|| / ||sigma_Hardy|| = {surface_difference:.4f}")
print("indentation stress (depth minus depth 0), ||a - b||_2 / ||b||_2 over the grid (all six components): the body's "
      "nu vs the atoms' Hardy stress" +
      (", the atomistic body's nu vs the atoms', the body's nu vs the atomistic body's" if ATOMISTIC else ""))
for r in rows:
    print(f"{r['depth']:>7.3f} {r['field_difference']:>10.4f} (zz {r['field_difference_zz']:.4f})" +
          (f" {r['atomistic_field_difference']:>10.4f} {r['body_vs_atomistic_field_difference']:>10.4f}" if ATOMISTIC else ""))
print(f"drawn: depth {d_field:g}, ||nu - sigma_Hardy|| / ||sigma_Hardy|| = {diff_all:.4f} (all components), "
      f"{diff_zz:.4f} (zz)")

# figures: force-depth; sigma_zz on the x-z plane through the indenter axis (mean of the two grid
# planes beside it), atoms | body | difference
fig, ax = plt.subplots(figsize=(5.5, 4))
ax.plot([r["depth"] for r in rows], [r["atoms_force"] for r in rows], "ko-", label="atoms (LAMMPS minimize)")
ax.plot([r["depth"] for r in rows], [r["body_force"] for r in rows], "s--", label="homogenized body (cg-pd FIRE)")
if ATOMISTIC:
    ax.plot([r["depth"] for r in rows], [r["atomistic_body_force"] for r in rows], "x:", label="atomistic body (cg-pd FIRE)")
ax.axvline(3 * H, color="grey", ls=":", lw=1, label="3 node spacings")
ax.set_xlabel("indenter depth d")
ax.set_ylabel("force on the indenter $F_z$")
ax.set_title(f"spherical indenter R = {R:g}, K = {K:g} (fcc LJ, T = 0)")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(f"{IND}/indent_force_depth.png", dpi=120)

jy = CELLS[1] - 1  # grid planes j = ny-1, ny (of 2 ny) sit at y = Ly/2 -+ a/4
cut = lambda s: 0.5 * (s[:, jy, :, 2] + s[:, jy + 1, :, 2]).T
x, z = pts[:, 0, 0, 0], pts[0, 0, :, 2]
panels = [(cut(sa), "atoms: Hardy $\\sigma_{zz}$"), (cut(sb), "body: $\\nu_{zz}$"), (cut(sb) - cut(sa), "body - atoms")]
lim = max(abs(cut(sa)).max(), abs(cut(sb)).max())
fig, axs = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
for a_, (f, t) in zip(axs, panels):
    im = a_.pcolormesh(x, z, f, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="nearest")
    a_.set_title(t)
    a_.set_xlabel("x")
    a_.set_aspect("equal")
axs[0].set_ylabel("z")
fig.colorbar(im, ax=axs, shrink=0.85, label="stress (tension positive)")
fig.suptitle(f"indentation stress (minus the relaxed slab's), depth {d_field:g}: "
             f"||nu - sigma|| / ||sigma|| = {diff_all:.3f} (zz: {diff_zz:.3f})", fontsize=10)
fig.savefig(f"{IND}/indent_stress_fields.png", dpi=120)

json.dump({"rows": rows, "node_spacing": H, "worst_beyond_3h": worst, "recomputed_force_relative": recheck,
           "field_depth": d_field, "field_difference": diff_all, "surface_stress_difference": surface_difference, "field_difference_zz": diff_zz,
           "cells": CELLS, "radius": R, "k": K}, open(f"{IND}/summary.json", "w"), indent=1)
here = os.path.dirname(os.path.abspath(__file__))
figs = os.path.join(here, "..", "..", "docs", "figures")
if os.path.isdir(figs) and os.path.realpath(IND) == os.path.realpath(os.path.join(here, "out", "indent")):
    for n in ("indent_force_depth.png", "indent_stress_fields.png"):
        shutil.copy(f"{IND}/{n}", os.path.join(figs, n))
