#!/usr/bin/python3
"""cg-density throughput, and the density histogram side by side with MDAnalysis' DensityAnalysis.

Usage: /usr/bin/python3 benchmarks/density/run_benchmark.py [--build build] [--work /tmp/cg-density-bench]
       [--threads 2] [--repeat 3] [--quick]
Makes a 32000-atom LJ fcc trajectory with cg-md (bench_md.toml: 91 frames), then times
  * the histogram: cg-density with a cell kernel whose half widths are half the grid spacing
    (exactly one grid point per atom: mass and number histograms / cell volume), and MDAnalysis
    DensityAnalysis (delta = 0.5, numpy histogramdd) on the same trajectory. Both run over 10 and
    over all frames; steady-state s/frame = (time(all) - time(10)) / (frames - 10), so start-up
    (process start, imports, opening the file, output, hashing) cancels. Both whole processes
    (cg-density: reading, per-atom statistics, stamping, output, the input's SHA-256 -- from the
    file's hash cache when current, and once more with CG_HASH_CACHE=0, hashed from its bytes;
    MDAnalysis: Universe + DensityAnalysis.run(), reading positions and velocities).
  * smooth kernels: atom-kernel stamps/s over the stamping time (FieldComputer::accumulate:
    binning, kernel evaluation, accumulation), and the Hardy stress' bond-point evaluations/s.
Each timing is the best of --repeat runs; the load average is printed with every row.
"""
import argparse, os, re, subprocess, sys, time

ap = argparse.ArgumentParser()
here = os.path.dirname(os.path.abspath(__file__))
ap.add_argument("--build", default=os.path.join(here, "..", "..", "build"))
ap.add_argument("--work", default="/tmp/cg-density-bench")
ap.add_argument("--threads", default=os.environ.get("OMP_NUM_THREADS", "2"))
ap.add_argument("--repeat", type=int, default=3)
ap.add_argument("--quick", action="store_true", help="skip the slow rows (all channels, Hardy stress)")
a = ap.parse_args()
bindir = os.path.join(os.path.abspath(a.build), "bin")
os.makedirs(a.work, exist_ok=True)
traj = os.path.join(a.work, "traj.h5")
env = dict(os.environ, OMP_NUM_THREADS=a.threads)
if not os.path.exists(traj):
    subprocess.run([os.path.join(bindir, "cg-md"), "-q", "-c", os.path.join(here, "bench_md.toml"), "-o", traj],
                   check=True, env=env)

def load():
    return os.getloadavg()[0]

PAT = re.compile(r"(\d+) frames of (\d+) atoms, (\d+) points, ([0-9.e+]+) atom stamps, ([0-9.e+]+) bond-point "
                 r"evaluations in ([0-9.e+-]+) s \(stamping ([0-9.e+-]+) s\)")

def cgd(sets, frames=None, extra_env=None):
    """Best of --repeat: dict with wall, stage, stamping seconds and counters."""
    out = os.path.join(a.work, "density.h5")
    cmd = [os.path.join(bindir, "cg-density"), "-q", traj, "-o", out] + sum([["--set", s] for s in sets], [])
    if frames:
        cmd += ["--set", f"frames.count={frames}"]
    best = None
    for _ in range(a.repeat):
        t = time.time()
        r = subprocess.run(cmd, check=True, env=dict(env, **(extra_env or {})), capture_output=True, text=True)
        wall = time.time() - t
        m = PAT.search(r.stdout)
        res = dict(wall=wall, frames=int(m[1]), atoms=int(m[2]), points=int(m[3]), stamps=float(m[4]),
                   bonds=float(m[5]), stage=float(m[6]), stamping=float(m[7]), load=load())
        if best is None or res["wall"] < best["wall"]:
            best = res
    return best

# --- histogram, side by side -------------------------------------------------------------------
import numpy as np
import MDAnalysis as mda
from MDAnalysis.coordinates.H5MD import H5MDReader
from MDAnalysis.analysis.density import DensityAnalysis
import h5py

with h5py.File(traj, "r") as f:
    nframes = f["particles/all/position/value"].shape[0]
    L = f["particles/all/box/edges/value"][0]
n = 63
hw = [L[k][k] / n / 2 for k in range(3)]
hist = ["kernel.type=\"cell\"", f"kernel.half_widths=[{hw[0]!r},{hw[1]!r},{hw[2]!r}]", f"grid.shape=[{n},{n},{n}]",
        "fields.stress=false", "fields.kinetic=false"]
short = 10
# The same work as DensityAnalysis (fields only) and, for comparison, with cg-density's per-atom
# statistics (mean, covariance, block sums over unwrapped positions) computed as well.
fields_only = hist + ["statistics.per_atom=false"]
c10 = cgd(fields_only, short)
call = cgd(fields_only)
cg_steady = (call["wall"] - c10["wall"]) / (call["frames"] - short)
# The same with the input's hash computed from its bytes (no cached user.cg.sha256 attribute):
# what the first run on a file that no cg tool wrote costs.
cold = cgd(fields_only, extra_env={"CG_HASH_CACHE": "0"})
s10 = cgd(hist, short)
sall = cgd(hist)
st_steady = (sall["wall"] - s10["wall"]) / (sall["frames"] - short)

def mda_run(nf):
    best = None
    for _ in range(a.repeat):
        code = (
            "import time,sys\nt=time.time()\nimport MDAnalysis as mda\nfrom MDAnalysis.coordinates.H5MD import H5MDReader\n"
            "from MDAnalysis.analysis.density import DensityAnalysis\n"
            f"u=mda.Universe.empty({call['atoms']}, trajectory=False)\n"
            f"u.load_new({traj!r}, format=H5MDReader, convert_units=False)\n"
            f"D=DensityAnalysis(u.atoms, delta=0.5, padding=0)\nD.run(stop={nf})\n"
            "print(D.results.density.grid.size)\n")
        t = time.time()
        r = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
        wall = time.time() - t
        res = dict(wall=wall, points=int(r.stdout.split()[-1]), load=load())
        if best is None or res["wall"] < best["wall"]:
            best = res
    return best

m10 = mda_run(short)
mall = mda_run(nframes)
mda_steady = (mall["wall"] - m10["wall"]) / (nframes - short)

print(f"threads {a.threads}, best of {a.repeat}; trajectory {traj}: {call['atoms']} atoms, {nframes} frames\n")
print("| histogram (one grid point per atom) | frames | grid points | steady-state s/frame | frames/s | process wall s (all frames) | load |")
print("|---|---|---|---|---|---|---|")
print(f"| cg-density cell kernel, half widths = spacing/2, {n}^3 grid (mass + number), statistics.per_atom=false | {call['frames']} | {call['points']} | "
      f"{cg_steady:.3g} | {1 / cg_steady:.3g} | {call['wall']:.2f} | {call['load']:.2f} |")
print(f"| the same, input hashed from its bytes (CG_HASH_CACHE=0) | {cold['frames']} | {cold['points']} | "
      f"| | {cold['wall']:.2f} | {cold['load']:.2f} |")
print(f"| the same with the per-atom statistics (default) | {sall['frames']} | {sall['points']} | "
      f"{st_steady:.3g} | {1 / st_steady:.3g} | {sall['wall']:.2f} | {sall['load']:.2f} |")
print(f"| MDAnalysis {mda.__version__} DensityAnalysis delta=0.5 (number histogram) | {nframes} | {mall['points']} | "
      f"{mda_steady:.3g} | {1 / mda_steady:.3g} | {mall['wall']:.2f} | {mall['load']:.2f} |")
print(f"\nsteady-state frames/s, cg-density / MDAnalysis: {mda_steady / cg_steady:.1f}x "
      f"({mda_steady / st_steady:.1f}x with the per-atom statistics); "
      f"process wall time (all frames): {mall['wall'] / call['wall']:.1f}x "
      f"({mall['wall'] / cold['wall']:.1f}x hashing the input's bytes); "
      f"cg-density stamping time alone {call['stamping'] / call['frames']:.3g} s/frame\n")

# --- smooth kernels -----------------------------------------------------------------------------
rows = []
grid = "grid.shape=[63,63,63]"  # spacing 0.504 sigma
dens = [grid, "fields.stress=false", "fields.kinetic=false"]
rows.append(("quartic_sphere R=1.0, density only (mass + number)", cgd(["kernel.radius=1.0"] + dens)))
rows.append(("step R=1.0, density only", cgd(["kernel.type=\"step\"", "kernel.radius=1.0"] + dens, 20)))
rows.append(("cubic_sphere R=1.0, density only", cgd(["kernel.type=\"cubic_sphere\"", "kernel.radius=1.0"] + dens, 20)))
rows.append(("quartic_sphere R=0.5 (~4 points/atom), density only", cgd(["kernel.radius=0.5"] + dens, 20)))
if not a.quick:
    rows.append(("quartic_sphere R=1.0, all 12 atom channels (velocities)", cgd(["kernel.radius=1.0", grid, "fields.stress=false"], 20)))
    rows.append(("quartic_sphere R=2.0, 32^3, all fields incl. Hardy stress", cgd(["kernel.radius=2.0", "grid.shape=[32,32,32]"], 3)))
print("| cg-density | frames | atoms | points | atom stamps/s (stamping time) | bond-point evals/s (stamping time) | stamping s/frame | stage s/frame | process wall s | load |")
print("|---|---|---|---|---|---|---|---|---|---|")
for label, r in rows:
    bp = r["bonds"] / r["stamping"] if r["bonds"] else 0.0
    print(f"| {label} | {r['frames']} | {r['atoms']} | {r['points']} | {r['stamps'] / r['stamping']:.3g} | {bp:.3g} | "
          f"{r['stamping'] / r['frames']:.3g} | {r['stage'] / r['frames']:.3g} | {r['wall']:.2f} | {r['load']:.2f} |")
