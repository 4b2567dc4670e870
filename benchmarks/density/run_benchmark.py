#!/usr/bin/python3
"""cg-density throughput vs MDAnalysis DensityAnalysis on the same H5MD trajectory.

Usage: /usr/bin/python3 benchmarks/density/run_benchmark.py [--build build] [--work /tmp/cg-density-bench]
Makes a 32000-atom LJ fcc trajectory with cg-md (bench_md.toml, 10 frames), then times
  * cg-density, density fields only (atom-kernel stamps/s), several kernels;
  * cg-density with the Hardy stress (bond-point evaluations/s);
  * MDAnalysis DensityAnalysis (histogram, one bin per atom) on the same frames and grid spacing.
Threads: OMP_NUM_THREADS (default 2). Prints a Markdown table.
"""
import argparse, os, re, subprocess, sys, time

ap = argparse.ArgumentParser()
here = os.path.dirname(os.path.abspath(__file__))
ap.add_argument("--build", default=os.path.join(here, "..", "..", "build"))
ap.add_argument("--work", default="/tmp/cg-density-bench")
ap.add_argument("--threads", default=os.environ.get("OMP_NUM_THREADS", "2"))
a = ap.parse_args()
bindir = os.path.join(os.path.abspath(a.build), "bin")
os.makedirs(a.work, exist_ok=True)
traj = os.path.join(a.work, "traj.h5")
env = dict(os.environ, OMP_NUM_THREADS=a.threads)
if not os.path.exists(traj):
    subprocess.run([os.path.join(bindir, "cg-md"), "-q", "-c", os.path.join(here, "bench_md.toml"), "-o", traj],
                   check=True, env=env)

rows = []
def cgd(label, sets):
    out = os.path.join(a.work, "density.h5")
    cmd = [os.path.join(bindir, "cg-density"), "-q", traj, "-o", out] + sum([["--set", s] for s in sets], [])
    t = time.time()
    r = subprocess.run(cmd, check=True, env=env, capture_output=True, text=True)
    wall = time.time() - t
    m = re.search(r"(\d+) frames of (\d+) atoms, (\d+) points, ([0-9.e+]+) atom stamps, ([0-9.e+]+) bond-point evaluations in ([0-9.e+-]+) s \(stamping ([0-9.e+-]+) s\)", r.stdout)
    frames, natoms, pts, st, bp, sec, stamp = int(m[1]), int(m[2]), int(m[3]), float(m[4]), float(m[5]), float(m[6]), float(m[7])
    rows.append((label, frames, natoms, pts, st / stamp, bp / stamp if bp else 0.0, stamp / frames, sec / frames, wall))
    return sec / frames

grid = "grid.shape=[63,63,63]"  # spacing 0.504 sigma, as MDAnalysis' delta = 0.5 below
t_q = cgd("cg-density quartic_sphere R=1.0, density only (mass + number)", ["kernel.radius=1.0", grid, "fields.stress=false", "fields.kinetic=false"])
cgd("cg-density step R=1.0, density only (mass + number)", ["kernel.type=step", "kernel.radius=1.0", grid, "fields.stress=false", "fields.kinetic=false"])
cgd("cg-density cubic_sphere R=1.0, density only (mass + number)", ["kernel.type=cubic_sphere", "kernel.radius=1.0", grid, "fields.stress=false", "fields.kinetic=false"])
cgd("cg-density quartic_sphere R=0.5 (~4 points/atom), density only (mass + number)", ["kernel.radius=0.5", grid, "fields.stress=false", "fields.kinetic=false"])
cgd("cg-density quartic_sphere R=1.0, all 12 atom channels (velocities, energies)", ["kernel.radius=1.0", grid, "fields.stress=false"])
cgd("cg-density quartic_sphere R=2.0, all fields incl. Hardy stress", ["kernel.radius=2.0", "grid.shape=[32,32,32]"])

# MDAnalysis
import MDAnalysis as mda
from MDAnalysis.coordinates.H5MD import H5MDReader
from MDAnalysis.analysis.density import DensityAnalysis
u = mda.Universe.empty(rows[0][2], trajectory=False)
u.load_new(traj, format=H5MDReader, convert_units=False)
t = time.time()
D = DensityAnalysis(u.atoms, delta=0.5, padding=0)
D.run()
mda_sec = time.time() - t
nf = len(u.trajectory)
mda_rate = rows[0][2] * nf / mda_sec
print(f"| method | frames | atoms | points | atom stamps/s (stamping time) | bond-point evals/s (stamping time) | stamping s/frame | stage s/frame | process wall s |")
print(f"|---|---|---|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]:.3g} | {r[5]:.3g} | {r[6]:.3g} | {r[7]:.3g} | {r[8]:.2f} |")
print(f"| MDAnalysis {mda.__version__} DensityAnalysis delta=0.5 (histogram, 1 bin/atom; includes reading) | {nf} | {rows[0][2]} | "
      f"{D.results.density.grid.size} | {mda_rate:.3g} (atom-bins/s) | - | - | {mda_sec / nf:.3g} | {mda_sec:.2f} |")
print(f"\nstage time per frame, MDAnalysis / cg-density (quartic R=1.0): {(mda_sec / nf) / t_q:.2f}x; "
      f"cg-density stamps/s over MDAnalysis atom-bins/s: {rows[0][4] / mda_rate:.1f}x")
