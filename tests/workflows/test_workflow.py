#!/usr/bin/python3
"""Integration test of one Makefile workflow (workflows/<case>) on reduced sizes.

Runs `make -j2` of the case into a fresh output folder with the built tools, then checks
  * the case's numbers against independent references, each with its tolerance and why
    (summary.json, written by workflows/summary.py or the case's own comparison script);
  * that a rerun with nothing changed has nothing to do (`make -q` exits 0);
  * that a changed configuration reruns exactly the stages that depend on it (`make -n -W FILE`:
    make's "what if FILE were new", which leaves the repository's files untouched).

Usage: test_workflow.py CASE --bin BUILD/bin --out DIR
The sizes are reduced through the workflows' own variables (<STAGE>_SET, STEPS, CHAINS), so the
Makefiles tested are the ones a user runs.
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
failures = []


def check(ok, what):
    print(("  ok    " if ok else "  FAIL  ") + what)
    if not ok:
        failures.append(what)


def close(value, reference, tol, what):
    rel = abs(value - reference) / abs(reference)
    check(rel <= tol, f"{what}: {value:.6g} vs {reference:.6g} (relative {rel:.2e}, tolerance {tol:g})")


def below(value, bound, what):
    check(value <= bound, f"{what}: {value:.3g} <= {bound:g}")


def make(folder, variables, *extra, quiet=False):
    cmd = ["make", "-C", folder, "--no-print-directory"] + [f"{k}={v}" for k, v in variables.items()]
    cmd += list(extra)
    return subprocess.run(cmd, capture_output=True, text=True)


def temperature_checks(runs, rel_bound):
    """A thermostatted PD run's mean temperature against its target: within 4 of its block standard
    errors, and the standard error itself bounded (rel_bound of the target), so a noisy run cannot
    pass by having a wide error bar."""
    for name, r in runs.items():
        err, t0 = r["error"], r["target"]
        check(t0 > 0, f"{name}: a temperature target")
        below(err / t0, rel_bound, f"{name}: standard error of the mean temperature / target")
        z = abs(r["T"] - t0) / err if err > 0 else math.inf
        below(z, 4.0, f"{name}: |T - target| in standard errors (T {r['T']:.5g}, target {t0:.5g})")


def check_bodies(s, speed_tol, kept_tol):
    """Every body's long-wave speeds against the crystal's lattice dynamics (the slopes of
    cg-dispersion's atoms source, itself checked against LAMMPS in the unit tests), and the strain
    energy kept through homogenization and rescaling (an exact property of both stages)."""
    crystal = s["crystal"]
    for name, b in s["bodies"].items():
        close(b["c_L"], crystal["c_L"], speed_tol, f"{name}: longitudinal long-wave speed vs the crystal's")
        if crystal.get("c_T") and "c_T" in b and crystal["c_T"] != crystal["c_L"]:
            close(b["c_T"], crystal["c_T"], speed_tol, f"{name}: transverse long-wave speed vs the crystal's")
        if "energy_kept" in b:
            below(b["energy_kept"], kept_tol, f"{name}: strain energy kept (largest relative change of c_ijkl)")


# --- the cases: reduced sizes and their checks ------------------------------------------------

def case_default(out, s):
    # T* = 0.1: the statistical body (Gaussian averages over independent atoms) is stiffer than
    # the crystal's T = 0 lattice dynamics, a documented approximation (docs/theory.md §9,
    # measured +9.5% on c_L, +7.9% on c_T): checked as stiffer, by less than 15%. Exact:
    # homogenization and rescaling keep c_ijkl (1e-10, round-off measured 1e-14).
    # The default body at T > 0 is the tdep body (cg-body model auto, docs/theory.md §9.1): it
    # softens as the MD crystal does (C11 49 against the T = 0 crystal's 57.9; measured c_L -7.9%,
    # c_T -1.0%): checked as softer, by less than 15% (its agreement with MD, 1%, is the unit test
    # body_Tdep.FccLjAtTemperatureMatchesTheMd). A statistical body keeps the check above.
    crystal = s["crystal"]
    for name, b in s["bodies"].items():
        for c in ("c_L", "c_T"):
            excess = b[c] / crystal[c] - 1
            if b.get("model") == "tdep":
                check(-0.15 < excess < 0, f"{name}: {c} {b[c]:.5g} softer than the T = 0 crystal's {crystal[c]:.5g} by {excess:+.2%} (-15% to 0, as the MD)")
            else:
                check(0 < excess < 0.15, f"{name}: {c} {b[c]:.5g} stiffer than the crystal's {crystal[c]:.5g} by {excess:+.2%} (0 to 15%)")
        if "energy_kept" in b:
            below(b["energy_kept"], 1e-10, f"{name}: strain energy kept (largest relative change of c_ijkl)")
    for src in ("atomistic", "homogenized", "rescaled"):
        below(s["dispersion"][src]["max"], 0.15, f"{src} body's dispersion vs the crystal's, largest relative error (k h <= pi/8)")
    temperature_checks(s["runs"], 0.05)


def case_chain1d(out, s):
    # the harmonic chain mu = M = h = 1: c = h sqrt(mu / M) = 1 exactly (Gaussian averages keep a
    # quadratic spring); every body keeps it. Tolerance 1e-4: the bodies sit at the atoms' mean
    # positions, whose spacings carry the sampling noise of the MD (variance ~1e-5 measured, it
    # enters c_ijkl through zeta^2), and the crystal's slope omega/q is taken at the path's
    # smallest q (1 - q^2/24 ~ 2e-5 below 1).
    for name, b in s["bodies"].items():
        close(b["c_L"], 1.0, 1e-4, f"{name}: long-wave speed vs the analytic 1")
    check_bodies(s, 1e-4, 1e-12)
    below(s["dispersion"]["atomistic"]["max"], 1e-6, "atomistic body's dispersion vs the chain's, largest relative error")
    temperature_checks(s["runs"], 0.10)


def case_fcc_lj(out, s):
    # T* = 0.01: the statistical body is within 1% of the T = 0 crystal (measured 0.6%)
    check_bodies(s, 0.015, 1e-10)
    below(s["dispersion"]["atomistic"]["max"], 0.015, "atomistic body's dispersion, largest relative error")
    temperature_checks(s["runs"], 0.05)


def case_cu_eam(out, s):
    # the T = 0 EAM body's force constants are the crystal's: its speeds equal the lattice
    # dynamics' to the finite-difference accuracy of the slope (1e-3)
    check_bodies(s, 1e-3, 1e-10)
    below(s["dispersion"]["atomistic"]["max"], 1e-6, "atomistic EAM body's dispersion vs the crystal's")
    temperature_checks(s["runs"], 0.05)


def case_peri_projectile(out, s):
    # the same deck, the same integrator: LAMMPS' kinetic energy to round-off growth over the
    # run (1e-9 over 200 steps, measured 1e-13), the same bonds broken
    below(s["ke_rel"], 1e-9, "kinetic energy cg-pd vs lmp, largest relative difference per thermo row")
    below(s["damage_rel"], 1e-12, "summed damage cg-pd vs lmp, largest relative difference")
    check(s["lmp_damage"] > 1.0, f"bonds break in the run (LAMMPS' summed damage {s['lmp_damage']:.4g})")


def case_stress_fields(out, s):
    # issue 18: the bodies' PD stress field within 2 % of the atoms' Hardy stress amplitude for
    # k delta <= 0.2 (every body). The atomistic body, whose bonds are the atoms' pair forces,
    # closer: 2e-3 (measured 7.0e-4; what is left is the atoms' Hardy stress on the current bonds
    # with grid-normalized weights, 2.5e-4 high on this grid of a/2, 0.9e-4 on a/4, while nu on
    # the reference segments does not depend on the grid). Every source's cos(kx) amplitude at
    # m = 1 (k delta = 0.08) against the independent k -> 0 limit, the homogeneous uniaxial
    # response of the crystal by a lattice sum: within 1e-3 (the long-wave and kernel
    # corrections are ~(k R)^2/10 ~ 3e-4; measured 1e-4 to 4e-4).
    rows = [r for r in s["rows"] if r["k_delta"] <= 0.2 + 1e-12]
    check(len(rows) > 0, "waves with k delta <= 0.2")
    for r in rows:
        for b, name in s["bodies"].items():
            below(r[b], 0.02, f"m = {r['m']}: {name}'s nu_xx vs the atoms', max deviation / amplitude")
        below(r["body"], 2e-3, f"m = {r['m']}: atomistic body's nu_xx vs the atoms', max deviation / amplitude")
    first = s["rows"][0]
    h = s["homogeneous_amplitude"]
    close(first["atoms_cos_amplitude"], h, 1e-3, f"m = {first['m']}: atoms' stress amplitude vs the homogeneous lattice sum")
    for b, name in s["bodies"].items():
        close(first[b + "_cos_amplitude"], h, 1e-3, f"m = {first['m']}: {name}'s stress amplitude vs the homogeneous lattice sum")


def case_stress_fields_indent(out, s):
    # issue 18: a slab pressed by a spherical indenter, atoms (LAMMPS minimize) and their
    # homogenized body (cg-pd FIRE): the body's force on the indenter within 5 % of the atoms'
    # beyond three node spacings of depth (the bound; measured +3.2 % on this slab at
    # d = 5, -1.9 % and +2.3 % at d = 5, 5.5 on the workflow's thicker one). The atomistic body
    # (the atoms' own bonds, fixed in the reference): within 2 % (measured -0.11 %; up to 1.3 %
    # on the full slab before its atoms slip; the body's family does not gain the pairs the
    # compression brings inside the cutoff). The atoms' force as LAMMPS printed it (f_ID[3])
    # against the same force recomputed from their relaxed positions: 1e-9 (the same sum in
    # another order, the positions stored in double precision).
    deep = [r for r in s["rows"] if r["depth"] > 3 * s["node_spacing"]]
    check(len(deep) > 0, "depths beyond three node spacings")
    for r in deep:
        below(abs(r["relative_difference"]), 0.05,
              f"depth {r['depth']:g}: |F_body / F_atoms - 1| (atoms {r['atoms_force']:.5g}, body {r['body_force']:.5g})")
        below(abs(r["atomistic_relative_difference"]), 0.02, f"depth {r['depth']:g}: |F_atomistic body / F_atoms - 1|")
    below(s["recomputed_force_relative"], 1e-9, "atoms' indenter force recomputed from the positions vs LAMMPS' f_ID[3]")
    check(math.isfinite(s["field_difference"]), f"stress fields compared (||nu - sigma|| / ||sigma|| = {s['field_difference']:.3g})")


# folder, make variables (reduced sizes), summary folder below OUT, the check, a configuration
# file to edit with the stages it must rerun and those it must not
CASES = {
    "default": dict(
        vars={"MD_SET": "--set run.sample_every=10 --set run.damping=5.0",
              "PD_SET": "--set run.steps=3000 --set run.dump_every=5"},
        check=case_default, edit=None),
    "chain1d": dict(
        vars={"CHAINS": "harmonic",
              "MD_SET": "--set run.production_steps=20000 --set run.equilibration_steps=1000",
              "PD_SET": "--set run.steps=20000"},
        sub="harmonic", check=case_chain1d,
        edit=("pd.toml", ["cg-pd", "cg-dispersion", "summary.py"], ["cg-md", "cg-density", "cg-body", "cg-homogenize", "cg-rescale"]),
        makefile="chain.mk", makevars={"CHAIN": "harmonic"}),
    "fcc-lj": dict(
        vars={"MD_SET": "--set run.production_steps=4000 --set run.equilibration_steps=1000",
              "PD_SET": "--set run.steps=2000"},
        check=case_fcc_lj,
        edit=("homogenize.toml", ["cg-homogenize", "cg-rescale", "cg-pd", "cg-dispersion"], ["cg-md", "cg-density", "cg-body"])),
    "cu-eam": dict(
        vars={"MD_SET": "--set run.production_steps=4000 --set run.equilibration_steps=1000",
              "PD_SET": "--set run.steps=4000"},
        check=case_cu_eam,
        edit=("pd.toml", ["cg-pd", "cg-dispersion"], ["cg-md", "cg-body", "cg-homogenize"])),
    "peri-projectile": dict(
        vars={"STEPS": "200"}, check=case_peri_projectile,
        edit=("projectile.toml", ["cg-pd", "compare.py"], ["target.in"])),
    # the full crystal (the longest wave needs its length), two of the six waves
    "stress-fields": dict(
        vars={"MODES": "1 2"}, check=case_stress_fields, goal="summary.txt",
        edit=("wave.py", ["cg-md", "cg-density", "cg-pd", "compare.py"], ["cg-body", "cg-homogenize", "cg-rescale"])),
    # the indentation of the same workflow on a thinner slab (6 cells instead of 8), one depth
    # beyond three node spacings, reached in one step from the relaxed slab
    "stress-fields-indent": dict(
        folder="stress-fields", summary_dir="indent", goal="indent/summary.txt", check=case_stress_fields_indent,
        vars={"INDENT_CELLS": "12 12 6", "INDENT_DEPTHS": "5"},
        edit=("homogenize.toml", ["cg-homogenize", "cg-pd", "indent_compare.py"], ["cg-md", "cg-density", "cg-body"])),
}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", choices=sorted(CASES))
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    c = CASES[a.case]
    folder = os.path.join(ROOT, "workflows", c.get("folder", a.case))
    out = os.path.abspath(a.out)
    shutil.rmtree(out, ignore_errors=True)
    variables = dict(c["vars"], BIN=os.path.abspath(a.bin), OUT=out)
    t0 = time.time()
    r = make(folder, variables, "-j2", *([os.path.join(out, c["goal"])] if "goal" in c else []))
    print(f"make -j2 of workflows/{a.case}: exit {r.returncode} in {time.time() - t0:.1f} s")
    if r.returncode != 0:
        print(r.stdout[-4000:], r.stderr[-4000:])
        sys.exit(1)
    sub = os.path.join(out, c.get("sub", c.get("summary_dir", "")))
    with open(os.path.join(sub, "summary.json")) as f:
        s = json.load(f)
    print(open(os.path.join(sub, "summary.txt")).read())
    c["check"](sub, s)

    # the make properties, on the Makefile that holds the stages
    mvars = dict(variables, **c.get("makevars", {}))
    if "sub" in c:
        mvars["OUT"] = sub
    extra = ["-f", c["makefile"]] if "makefile" in c else []
    goal = [os.path.join(out, c["goal"]) if "goal" in c else os.path.join(sub, "summary.txt")]
    q = make(folder, mvars, "-q", *extra, *goal)
    check(q.returncode == 0, "a rerun with nothing changed has nothing to do (make -q)")
    if c["edit"]:
        edited, rerun, kept = c["edit"]
        n = make(folder, mvars, "-n", "-W", edited, *extra, *goal)
        for tool in rerun:
            check(re.search(re.escape(tool), n.stdout) is not None, f"editing {edited} reruns {tool}")
        for tool in kept:
            check(re.search(r"/" + re.escape(tool) + r"\b", n.stdout) is None and
                  re.search(r"\b" + re.escape(tool) + r"\b", n.stdout) is None,
                  f"editing {edited} leaves {tool}'s output alone")
    if failures:
        print(f"{len(failures)} check(s) failed")
        sys.exit(1)
    shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
