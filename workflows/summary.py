#!/usr/bin/python3
"""The one-screen summary of a workflow's outputs (workflows/common.mk, stage 8): where each output
is; the elastic constants and [100] (1D: axial) long-wave speeds of the bodies' bonds, summed with
numpy from the files (c_ijkl = 1/V sum_I sum_k 1/2 V_I V_J C_ik zeta_j zeta_l), against the
crystal's (the slopes of its lattice dynamics); the strain energy kept through homogenization and
rescaling; the dispersion error of every source against the crystal; each PD run's temperature.
Bodies are the folder's body.h5 files (body.h5 first, then homogenized, then rescaled ones), PD
runs its cg-pd trajectories (each run's body is the input its provenance names).
Usage: summary.py OUT_DIR [--json FILE]   (--json: the numbers as JSON too, for the workflow tests)"""
import glob
import json
import math
import os
import sys
import tomllib

import h5py
import numpy as np

out = sys.argv[1]
json_path = sys.argv[3] if len(sys.argv) == 4 and sys.argv[2] == "--json" else None
numbers = {"bodies": {}, "dispersion": {}, "runs": {}}


def path(name):
    return os.path.join(out, name)


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def kind_of(name):
    try:
        with h5py.File(path(name), "r") as f:
            if text(f.attrs.get("format", "")) == "cg-body":
                return "body"
            if "h5md" in f and text(f["h5md/creator"].attrs.get("name", "")) == "cg-pd":
                return "pd"
    except OSError:
        pass
    return None


def elastic(f):
    vol = f["nodes/volume"][...]
    off = f["bonds/offsets"][...]
    J = f["bonds/partners"][...]
    z = f["bonds/xi"][...]
    C = f["bonds/micromodulus_tensor"][...]
    I = np.repeat(np.arange(len(vol)), np.diff(off))
    w = 0.5 * vol[I] * vol[J]
    c = np.einsum("k,kij,kl,km->iljm", w, C, z, z) / vol.sum()  # c[i,l,j,m] = c_iljm
    if "state/modulus" in f:  # the many-body state term (docs/schemas/body.md): row 3 i + l, column 3 j + m
        c = c + f["state/modulus"][...].reshape(3, 3, 3, 3)
    rho = f["nodes/mass"][...].sum() / vol.sum()
    return c, rho


def slope_speeds(f, source):
    """Long-wave speeds along x of a dispersion source: omega/|q| at its smallest q along x."""
    g = f["sources/" + source]
    q, om = g["q"][...], g["omega"][...]
    n = np.linalg.norm(q, axis=1)
    along = np.where((n > 0) & (np.abs(q[:, 1]) < 1e-9 * n) & (np.abs(q[:, 2]) < 1e-9 * n))[0]
    if len(along) == 0:
        return None
    k = along[np.argmin(n[along])]
    w = np.sort(om[k]) / n[k]
    return w[-1], w[0]  # longitudinal (highest), transverse (lowest)


def order(name):
    return (0 if name == "body.h5" else 1 if name.startswith("hom") else 2, name)


files = sorted(os.path.basename(p) for p in glob.glob(path("*.h5")))
bodies = sorted([f for f in files if kind_of(f) == "body"], key=order)
runs = [f for f in files if kind_of(f) == "pd"]
lines = [f"cg workflow summary: {os.path.abspath(out)}", ""]
dim = 3
with h5py.File(path("traj.h5"), "r") as f:
    T = f["observables/temperature/value"][...]
    units = text(f["parameters"].attrs.get("units", "lj"))
    if "parameters/dimension" in f:
        dim = int(f["parameters/dimension"][()])
    n = f["particles/all/position/value"].shape
    lines.append(f"  traj.h5          cg-md: {n[1]} atoms, {n[0]} frames, mean T {np.mean(T):.5g} ({units} units)")
if os.path.exists(path("density.h5")):
    with h5py.File(path("density.h5"), "r") as f:
        kernel = ", ".join(x.strip() for x in text(f["parameters/kernel"][()]).splitlines() if x.strip())
        lines.append(f"  density.h5       cg-density: {int(f['parameters/frames_used'][()])} frames, kernel {kernel}")
if bodies:
    with h5py.File(path(bodies[0]), "r") as f:
        dim = int(f.attrs.get("dimension", dim))
consts = {}
models = {}
for name in bodies:
    with h5py.File(path(name), "r") as f:
        consts[name] = elastic(f)
        # a tdep body's later stages keep its bonds and its history line
        hist = [text(h) for h in f["history"][...]] if "history" in f else []
        models[name] = "tdep" if any("tdep body" in h for h in hist) else "statistical"
        lines.append(f"  {name:16s} {text(f.attrs['kind'])} body: {len(f['nodes/volume'])} nodes, {len(f['bonds/partners'])} bonds, "
                     f"horizon {f.attrs['horizon']:.4g}, T {f.attrs['temperature']:.4g}")
for name in runs:
    with h5py.File(path(name), "r") as f:
        lines.append(f"  {name:16s} cg-pd: {f['observables/temperature/value'].shape[0]} frames")
figs = [x for x in ("dispersion.csv", "dispersion.h5", "dispersion.png") if os.path.exists(path(x))]
if figs:
    lines.append("  " + ", ".join(figs) + ", dispersion.<source>.band.yaml (phonopy-bandplot)")
lines.append("")

ref = None
if os.path.exists(path("dispersion.h5")):
    with h5py.File(path("dispersion.h5"), "r") as f:
        if "sources/atoms" in f:
            ref = slope_speeds(f, "atoms")
# LAMMPS' mvv2e: m v^2 in energy units (speeds from moduli: c^2 = C / (rho mvv2e))
mvv2e = {"lj": 1.0, "metal": 1.0364269e-4, "real": 48.88821291 ** 2, "si": 1.0}[units]
if consts:
    axes = "axial" if dim == 1 else "[100]"
    lines.append(f"Elastic constants (bonds + state term) and {axes} long-wave speeds c_L = sqrt(C11/rho)" +
                 (", c_T = sqrt(C44/rho):" if dim > 1 else ":"))
    if ref:
        lines.append(f"  {'crystal (lattice dynamics)':24s} c_L {ref[0]:8.4f}" + (f"  c_T {ref[1]:8.4f}" if dim > 1 else ""))
        numbers["crystal"] = {"c_L": ref[0], "c_T": ref[1]}
    base = None
    for name, (c, rho) in consts.items():
        C11, C12, C44 = c[0, 0, 0, 0], c[0, 0, 1, 1], c[0, 1, 0, 1]
        cl, ct = math.sqrt(max(C11, 0) / (rho * mvv2e)), math.sqrt(max(C44, 0) / (rho * mvv2e))
        keep = ""
        numbers["bodies"][name] = {"c_L": cl, "c_T": ct, "C11": C11, "C12": C12, "C44": C44, "model": models[name]}
        if base is None:
            base = c
        else:
            kept = np.abs(c - base).max() / np.abs(base).max()
            numbers["bodies"][name]["energy_kept"] = kept
            keep = f"  energy kept to {kept:.1e}"
        vs = ""
        if ref:
            vs = f" ({cl / ref[0] - 1:+.2%}" + (f", {ct / ref[1] - 1:+.2%})" if dim > 1 else ")")
        shear = f"  c_T {ct:8.4f}" if dim > 1 else ""
        moduli = f"C11 {C11:.4g} C12 {C12:.4g} C44 {C44:.4g}" if dim > 1 else f"EA {C11:.5g}"
        lines.append(f"  {name:24s} c_L {cl:8.4f}{shear}{vs}  {moduli}{keep}")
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
                    lines.append(f"  {s:24s} no point to compare")
                    continue
                at = f"  (at its longest waves, |q| = {lim[sel[0]]:.3g})" if lim[sel[0]] != kmax else ""
                # trajectory sources: their statistical error at the compared points
                sig = ""
                g2 = f["sources/" + s]
                if "omega_error" in g2:
                    q = np.linalg.norm(g2["q"][...], axis=1)
                    use = (q > 0) & (q <= lim[sel[0]] * (1 + 1e-9) if lim[sel[0]] > 0 else q > 0)
                    om, er = g2["omega"][...][use], g2["omega_error"][...][use]
                    ok = np.abs(om) > 0
                    if ok.any():
                        sig = f"  (statistical error {np.sqrt(np.mean((er[ok] / np.abs(om[ok])) ** 2)):.2%} rms)"
                numbers["dispersion"][s] = {"max": float(mx[sel].max()), "rms": float(np.sqrt(np.mean(rms[sel] ** 2)))}
                lines.append(f"  {s:24s} max {mx[sel].max():7.2%}   rms {np.sqrt(np.mean(rms[sel] ** 2)):7.2%}{at}{sig}")
            lines.append("")

if bodies:
    with h5py.File(path(bodies[0]), "r") as f:
        tdep = models.get(bodies[0]) == "tdep"
        if f.attrs["temperature"] > 0 and dim > 1 and tdep:
            lines.append("At T > 0 the tdep body (effective force constants fitted to the MD's forces) softens with the")
            lines.append("crystal, as the MD does (C11, C12, C44 within 1% of MD's at T* = 0.1): docs/theory.md §9.1.")
            lines.append("")
        elif f.attrs["temperature"] > 0 and dim > 1:
            lines.append("At T > 0 the statistical body (thermal Gaussian averages of the pair potential over independent atoms)")
            lines.append("is stiffer than the crystal, while the MD softens: docs/theory.md, 'Finite temperature'.")
            lines.append("")
for name in runs:
    with h5py.File(path(name), "r") as f:
        T = f["observables/temperature/value"][...]
        inputs = [text(x) for x in f["provenance/input_files"][...]] if "provenance/input_files" in f else []
        params = tomllib.loads(text(f["provenance/parameters"][()])) if "provenance/parameters" in f else {}
    body = next((os.path.basename(x) for x in inputs if os.path.basename(x) in bodies), "")
    t_run = params.get("run", {}).get("temperature")
    half = T[len(T) // 2:]
    blocks = np.array([b.mean() for b in np.array_split(half, 5)])
    err = blocks.std(ddof=1) / math.sqrt(5)
    target = ""
    t0 = float(t_run) if t_run is not None else 0.0
    what = "Langevin target"
    if t_run is None and body:  # the run took its body's temperature
        with h5py.File(path(body), "r") as f:
            t0, what = float(f.attrs["temperature"]), "the body's"
    if t0 > 0 and err > 0:
        target = f" ({what} {t0:.5g}: {(half.mean() - t0) / err:+.1f} standard errors)"
    numbers["runs"][name] = {"T": float(half.mean()), "error": float(err), "target": t0}
    lines.append(f"PD run {name}: mean temperature over its second half {half.mean():.5g} +- {err:.2g}{target}")
if "dispersion.png" in figs:
    lines.append(f"Figure: {os.path.abspath(path('dispersion.png'))}")
print("\n".join(lines))
if json_path:
    with open(json_path + ".tmp", "w") as f:
        json.dump(numbers, f, indent=1, default=float)
    os.replace(json_path + ".tmp", json_path)
