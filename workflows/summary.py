#!/usr/bin/python3
"""The one-screen summary of a workflow's outputs (workflows/common.mk, stage 8): where each output
is; the elastic constants and [100] long-wave speeds of the bodies' bonds (summed with numpy from
the files: c_ijkl = 1/V sum_I sum_k 1/2 V_I V_J C_ik zeta_j zeta_l) against the crystal's
(the slopes of its lattice dynamics); the strain energy kept through homogenization and
rescaling; the dispersion error of every source against the crystal; the PD run's temperature.
Usage: summary.py OUT_DIR"""
import math
import os
import sys

import h5py
import numpy as np

out = sys.argv[1]


def path(name):
    return os.path.join(out, name)


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def elastic(f):
    vol = f["nodes/volume"][...]
    off = f["bonds/offsets"][...]
    J = f["bonds/partners"][...]
    z = f["bonds/xi"][...]
    C = f["bonds/micromodulus_tensor"][...]
    I = np.repeat(np.arange(len(vol)), np.diff(off))
    w = 0.5 * vol[I] * vol[J]
    c = np.einsum("k,kij,kl,km->iljm", w, C, z, z) / vol.sum()  # c[i,l,j,m] = c_iljm
    rho = f["nodes/mass"][...].sum() / vol.sum()
    return c, rho


def slope_speeds(f, source):
    """[100] long-wave speeds of a dispersion source: omega/|q| at its smallest q along x."""
    g = f["sources/" + source]
    q, om = g["q"][...], g["omega"][...]
    n = np.linalg.norm(q, axis=1)
    along = np.where((n > 0) & (np.abs(q[:, 1]) < 1e-9 * n) & (np.abs(q[:, 2]) < 1e-9 * n))[0]
    if len(along) == 0:
        return None
    k = along[np.argmin(n[along])]
    w = np.sort(om[k]) / n[k]
    return w[-1], w[0]  # longitudinal (highest), transverse (lowest)


lines = [f"cg workflow summary: {os.path.abspath(out)}", ""]
meta = {}
with h5py.File(path("traj.h5"), "r") as f:
    T = f["observables/temperature/value"][...]
    units = text(f["parameters/units"][()]) if "parameters/units" in f else "lj"
    n = f["particles/all/position/value"].shape
    meta["T_md"] = float(np.mean(T))
    lines.append(f"  traj.h5          cg-md: {n[1]} atoms, {n[0]} frames, mean T {np.mean(T):.5g} ({units} units)")
if os.path.exists(path("density.h5")):
    with h5py.File(path("density.h5"), "r") as f:
        kernel = ", ".join(x.strip() for x in text(f["parameters/kernel"][()]).splitlines() if x.strip())
        lines.append(f"  density.h5       cg-density: {int(f['parameters/frames_used'][()])} frames, kernel {kernel}")
bodies = [("body.h5", "atomistic"), ("homogenized.h5", "homogenized"), ("rescaled.h5", "rescaled")]
consts = {}
for name, label in bodies:
    if not os.path.exists(path(name)):
        continue
    with h5py.File(path(name), "r") as f:
        c, rho = elastic(f)
        consts[label] = (c, rho)
        lines.append(f"  {name:16s} {label} body: {len(f['nodes/volume'])} nodes, {len(f['bonds/partners'])} bonds, "
                     f"horizon {f.attrs['horizon']:.4g}, T {f.attrs['temperature']:.4g}")
if os.path.exists(path("pd.h5")):
    with h5py.File(path("pd.h5"), "r") as f:
        T = f["observables/temperature/value"][...]
        half = T[len(T) // 2:]
        nblock = 5
        blocks = np.array([b.mean() for b in np.array_split(half, nblock)])
        err = blocks.std(ddof=1) / math.sqrt(nblock)
        meta["T_pd"], meta["T_pd_err"] = float(half.mean()), float(err)
        lines.append(f"  pd.h5            cg-pd: {len(T)} frames, the rescaled body's own bonds")
figs = [x for x in ("dispersion.csv", "dispersion.h5", "dispersion.png") if os.path.exists(path(x))]
if figs:
    lines.append("  " + ", ".join(figs) + ", dispersion.<source>.band.yaml (phonopy-bandplot)")
lines.append("")

if consts:
    lines.append("Elastic constants of the bonds and [100] long-wave speeds c_L = sqrt(C11/rho), c_T = sqrt(C44/rho):")
    ref = None
    if os.path.exists(path("dispersion.h5")):
        with h5py.File(path("dispersion.h5"), "r") as f:
            if "sources/atoms" in f:
                ref = slope_speeds(f, "atoms")
    if ref:
        lines.append(f"  {'crystal (T = 0 lattice dynamics)':34s} c_L {ref[0]:8.4f}  c_T {ref[1]:8.4f}")
    base = None
    for label, (c, rho) in consts.items():
        C11, C12, C44 = c[0, 0, 0, 0], c[0, 0, 1, 1], c[0, 1, 0, 1]
        cl, ct = math.sqrt(max(C11, 0) / rho), math.sqrt(max(C44, 0) / rho)
        keep = ""
        if base is None:
            base = c
        else:
            keep = f"  strain energy kept to {np.abs(c - base).max() / np.abs(base).max():.1e}"
        vs = f" ({cl / ref[0] - 1:+.1%}, {ct / ref[1] - 1:+.1%})" if ref else ""
        lines.append(f"  {label + ' body':34s} c_L {cl:8.4f}  c_T {ct:8.4f}{vs}  C11 {C11:.4g} C12 {C12:.4g} C44 {C44:.4g}{keep}")
    lines.append("")

if os.path.exists(path("dispersion.h5")):
    with h5py.File(path("dispersion.h5"), "r") as f:
        if "comparison" in f:
            g = f["comparison"]
            kmax = g.attrs["k_max"]
            src = [text(s) for s in g["source"][...]]
            mx, rms = g["max_rel_error"][...], g["rms_rel_error"][...]
            lim = g["k_limit"][...] if "k_limit" in g else np.full(len(src), kmax)
            npts = g["npoints"][...]
            lines.append(f"Dispersion against the crystal's lattice dynamics ({text(g.attrs['reference'])}), "
                         f"{'|q| <= %.3g' % kmax if kmax > 0 else 'whole path'}: largest and rms relative error over the branches")
            for s in dict.fromkeys(src):
                sel = [i for i, x in enumerate(src) if x == s]
                if npts[sel].max() == 0:
                    lines.append(f"  {s:16s} no point to compare")
                    continue
                at = f"  (at its longest waves, |q| = {lim[sel[0]]:.3g})" if lim[sel[0]] != kmax else ""
                lines.append(f"  {s:16s} max {mx[sel].max():7.2%}   rms {np.sqrt(np.mean(rms[sel] ** 2)):7.2%}{at}")
            lines.append("")

with h5py.File(path("body.h5"), "r") as f:
    if f.attrs["temperature"] > 0:
        lines.append("At T > 0 the statistical body (thermal Gaussian averages of the pair potential over independent atoms)")
        lines.append("is stiffer than the crystal, while the MD softens: docs/theory.md, 'Finite temperature'.")
        lines.append("")
if "T_pd" in meta:
    target = None
    with h5py.File(path("rescaled.h5"), "r") as f:
        target = float(f.attrs["temperature"])
    z = (meta["T_pd"] - target) / meta["T_pd_err"] if meta["T_pd_err"] > 0 else float("inf")
    lines.append(f"PD run: mean temperature over its second half {meta['T_pd']:.5g} +- {meta['T_pd_err']:.2g} "
                 f"(Langevin target {target:.5g}: {z:+.1f} standard errors)")
if "dispersion.png" in figs:
    lines.append(f"Figure: {os.path.abspath(path('dispersion.png'))}")
print("\n".join(lines))
