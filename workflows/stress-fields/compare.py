"""Compares the bodies' PD stress fields with the atoms' Hardy stress, wave by wave.
compare.py OUT "MODES" [STRAIN]: reads OUT/wave{0,M}/density.h5 and OUT/wave{0,M}/pd_{body,homogenized,
rescaled}.stress.h5; prints the summary, writes OUT/deviation.csv, OUT/summary.json (the numbers,
for the workflow test) and the two figures (also copied to docs/figures/ when OUT is this
folder's own out/: a reduced test run leaves the documented figures alone)."""
import json
import math
import os
import shutil
import sys

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

OUT, MODES = sys.argv[1], [int(m) for m in sys.argv[2].split()]
A_LAT, CELLS = 1.5496, 128
L = A_LAT * CELLS
BODIES = {"body": ("atomistic body", 2.5), "homogenized": ("homogenized, h = a", 2.5), "rescaled": ("rescaled, 2 delta", 5.0)}
DELTA = 2.5  # the atoms' cutoff: the horizon k delta is quoted with


def sxx(path):
    with h5py.File(path, "r") as f:
        return f["fields/stress"][..., 0]  # [nx, ny, nz], tension positive, pressure units


def grid_x(path):
    with h5py.File(path, "r") as f:
        return f["grid/points"][:, 0, 0, 0]


def homogeneous_response(strain):
    """Independent reference: the Piola stress increment dP_xx of the T = 0 crystal under the
    homogeneous uniaxial strain F = diag(1 + e, 1, 1), by a direct lattice sum of the lj/cut 2.5
    pair forces (central difference, e = +-strain), the k -> 0 limit of every source's amplitude."""
    import itertools
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * A_LAT
    cells = np.array(list(itertools.product(range(-3, 4), repeat=3))) * A_LAT
    X = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    X = X[(np.linalg.norm(X, axis=1) > 1e-9)]

    def pxx(e):
        Y = X * np.array([1 + e, 1, 1])
        r = np.linalg.norm(Y, axis=1)
        use = r < 2.5
        dphi = -24 * (2 / r**13 - 1 / r**7)  # phi'(r), epsilon = sigma = 1
        return 0.5 * np.sum((dphi * Y[:, 0] * X[:, 0] / r)[use]) / (A_LAT**3 / 4)
    return 0.5 * (pxx(strain) - pxx(-strain))


atoms0 = sxx(f"{OUT}/wave0/density.h5")
pd0 = {b: sxx(f"{OUT}/wave0/pd_{b}.stress.h5") for b in BODIES}
rows, profiles = [], {}
for m in MODES:
    k = 2 * math.pi * m / L
    at = sxx(f"{OUT}/wave{m}/density.h5") - atoms0
    amp = 0.5 * (at.max() - at.min())
    xg = grid_x(f"{OUT}/wave{m}/density.h5")
    c = np.broadcast_to(np.cos(k * xg)[:, None, None], at.shape)  # the wave's cos(kx) on the grid
    row = {"m": m, "k": k, "k_delta": k * DELTA, "atoms_amplitude": amp,
           "atoms_cos_amplitude": float((at * c).sum() / (c * c).sum())}
    for b in BODIES:
        pd = sxx(f"{OUT}/wave{m}/pd_{b}.stress.h5") - pd0[b]
        row[b] = float(np.abs(pd - at).max() / amp)
        row[b + "_cos_amplitude"] = float((pd * c).sum() / (c * c).sum())
        profiles[(m, b)] = pd.mean(axis=(1, 2))
    profiles[(m, "atoms")] = at.mean(axis=(1, 2))
    rows.append(row)

with open(f"{OUT}/deviation.csv", "w") as f:
    f.write("m,k,k_delta,atoms_amplitude," + ",".join(f"deviation_{b}" for b in BODIES) + "\n")
    for r in rows:
        f.write(f"{r['m']},{r['k']:.8g},{r['k_delta']:.6g},{r['atoms_amplitude']:.8g}," + ",".join(f"{r[b]:.6g}" for b in BODIES) + "\n")

STRAIN = float(sys.argv[3]) if len(sys.argv) > 3 else 1e-4
homogeneous = homogeneous_response(STRAIN)
print("PD stress field nu of the bodies vs the atoms' Hardy stress (quartic kernel R = a, grid of two points per cell and axis),")
print(f"u_x = A sin(k x) at T = 0, strain amplitude kA = {STRAIN:g}; deviation = max|nu_xx - sigma_xx| / amplitude of sigma_xx")
print(f"{'m':>3} {'k delta':>8} " + " ".join(f"{BODIES[b][0]:>20}" for b in BODIES))
for r in rows:
    print(f"{r['m']:>3} {r['k_delta']:>8.3f} " + " ".join(f"{r[b]:>20.3e}" for b in BODIES))
small = [r for r in rows if r["k_delta"] <= 0.2 + 1e-12]
for b in BODIES:
    worst = max(r[b] for r in small) if small else float("nan")
    print(f"{BODIES[b][0]}: largest deviation for k delta <= 0.2: {worst:.3e} ({'within' if worst <= 0.02 else 'OUTSIDE'} 2 %)")

fig, ax = plt.subplots(figsize=(6, 4))
kd = [r["k_delta"] for r in rows]
for b in BODIES:
    ax.loglog(kd, [max(r[b], 1e-16) for r in rows], "o-", label=BODIES[b][0])
ax.axhline(0.02, color="k", ls=":", lw=1, label="2 %")
ax.axvline(0.2, color="grey", ls="--", lw=1)
ax.set_xlabel(r"$k\delta$ ($\delta$ = 2.5, the atoms' cutoff)")
ax.set_ylabel(r"max $|\nu_{xx} - \sigma^{Hardy}_{xx}|$ / stress amplitude")
ax.set_title("PD stress field vs the atoms (fcc LJ, T = 0)")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(f"{OUT}/stress_field_deviation.png", dpi=120)

mplot = MODES[min(len(MODES) - 1, 3)]
fig, ax = plt.subplots(figsize=(6, 4))
x = grid_x(f"{OUT}/wave{mplot}/density.h5")
ax.plot(x, profiles[(mplot, "atoms")], "k-", lw=2, label="atoms (Hardy, cg-density)")
for b in BODIES:
    ax.plot(x, profiles[(mplot, b)], "--", label=f"{BODIES[b][0]} (cg-pd nu)")
ax.set_xlabel("x")
ax.set_ylabel(r"$\sigma_{xx}$ - undisplaced (y, z mean)")
ax.set_title(f"m = {mplot}, k delta = {2 * math.pi * mplot / L * DELTA:.2f}")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(f"{OUT}/stress_field_profile.png", dpi=120)
here = os.path.dirname(os.path.abspath(__file__))
print(f"cos(kx) amplitude of the stress, m = {MODES[0]}: atoms {rows[0]['atoms_cos_amplitude']:.6g}, " +
      ", ".join(f"{b} {rows[0][b + '_cos_amplitude']:.6g}" for b in BODIES) +
      f"; homogeneous strain (lattice sum, k -> 0) {homogeneous:.6g}")
json.dump({"rows": rows, "homogeneous_amplitude": homogeneous, "bodies": {b: BODIES[b][0] for b in BODIES}}, open(f"{OUT}/summary.json", "w"), indent=1, default=float)
figs = os.path.join(here, "..", "..", "docs", "figures")
if os.path.isdir(figs) and os.path.realpath(OUT) == os.path.realpath(os.path.join(here, "out")):
    for n in ("stress_field_deviation.png", "stress_field_profile.png"):
        shutil.copy(f"{OUT}/{n}", os.path.join(figs, n))
