#!/usr/bin/python3
"""cg-dispersion benchmarks against phonopy (lattice dynamics) and a NumPy SED (see run.sh).

Times are wall clock of whole processes (cg-dispersion, lmp) or of the Python stages (phonopy,
NumPy), peak memory is the maximum resident set size (/usr/bin/time -v for processes,
getrusage for this script's own stages). Prints Markdown tables."""
import argparse
import os
import re
import resource
import subprocess
import sys
import time

import h5py
import numpy as np

A_CU = 3.615
M_CU = 63.55  # what LAMMPS' pair_style eam takes from Cu_u3.eam
POT = "/usr/share/lammps/potentials/Cu_u3.eam"


def timed(cmd, cwd):
    """Run a command under /usr/bin/time -v: (wall seconds, peak RSS MiB, stdout)."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit("failed: %s\n%s" % (" ".join(cmd), p.stderr))
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1)) / 1024
    return wall, rss, p.stdout


def self_rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


# ---------------------------------------------------------------------------------------------
# 1. Lattice dynamics on a 4000-atom supercell
def fcc_path_points():
    pts = {"G": (0, 0, 0), "X": (1, 0, 0), "W": (1, 0.5, 0), "K": (0.75, 0.75, 0), "L": (0.5, 0.5, 0.5), "U": (1, 0.25, 0.25)}
    lines = [["G", "X", "W", "K", "G", "L", "U", "W", "L", "K"], ["U", "X"]]
    segs = []
    for line in lines:
        segs += [(line[i], line[i + 1]) for i in range(len(line) - 1)]
    return pts, segs


def cg_lattice_dynamics(args, cells, method):
    w = args.work
    with open(os.path.join(w, "cu.toml"), "w") as f:
        f.write('units = "metal"\nmasses = [%r]\n[lattice]\nstyle = "fcc"\nconstant = %r\nreplicate = [%d, %d, %d]\n'
                '[potential]\nstyle = "eam"\nfile = "%s"\n' % (M_CU, A_CU, cells, cells, cells, POT))
    extra = 'method = "finite_displacement"\nsupercell = [%d, %d, %d]\ndisplacement = 0.01\n' % (cells, cells, cells) \
        if method == "fd" else 'method = "analytic"\n'
    with open(os.path.join(w, "ld.toml"), "w") as f:
        f.write('[path]\nlattice = "fcc"\npoints = 200\n[source.cu]\nkind = "lattice_dynamics"\nspec = "cu.toml"\n' + extra)
    return timed([os.path.join(args.bin, "cg-dispersion"), "-q", "-c", "ld.toml", "-o", "ld_%s.csv" % method,
                  "--no-figure", "--no-band-yaml"], w)


def write_lammps_data(path, cell, frac, masses):
    n = len(frac)
    x = frac @ cell
    with open(path, "w") as f:
        f.write("phonopy supercell\n\n%d atoms\n1 atom types\n\n0 %.17g xlo xhi\n0 %.17g ylo yhi\n0 %.17g zlo zhi\n\n"
                "Masses\n\n1 %.17g\n\nAtoms # atomic\n\n" % (n, cell[0, 0], cell[1, 1], cell[2, 2], masses[0]))
        for i in range(n):
            f.write("%d 1 %.17g %.17g %.17g\n" % (i + 1, x[i, 0], x[i, 1], x[i, 2]))


def phonopy_lattice_dynamics(args, cells, symmetry):
    from phonopy import Phonopy
    from phonopy.structure.atoms import PhonopyAtoms
    w = args.work
    t = {}
    t0 = time.perf_counter()
    unit = PhonopyAtoms(symbols=["Cu"] * 4, cell=np.eye(3) * A_CU,
                        scaled_positions=[[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]], masses=[M_CU] * 4)
    ph = Phonopy(unit, supercell_matrix=np.eye(3, dtype=int) * cells,
                 primitive_matrix=[[0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]], is_symmetry=symmetry)
    t["init"] = time.perf_counter() - t0
    ph.generate_displacements(distance=0.01)
    scs = ph.supercells_with_displacements
    t["displacements"] = time.perf_counter() - t0 - t["init"]
    forces, lmp_wall, lmp_rss = [], 0.0, 0.0
    for k, sc in enumerate(scs):
        write_lammps_data(os.path.join(w, "ph%d.data" % k), sc.cell, sc.scaled_positions, [M_CU])
        with open(os.path.join(w, "ph%d.in" % k), "w") as f:
            f.write("units metal\natom_style atomic\nboundary p p p\natom_modify map array\nread_data ph%d.data\n"
                    "pair_style eam\npair_coeff * * %s\nrun 0\nwrite_dump all custom ph%d.f id fx fy fz modify sort id "
                    "format float %%.17g\n" % (k, POT, k))
        wall, rss, _ = timed(["lmp", "-in", "ph%d.in" % k, "-log", "none", "-screen", "none"], w)
        lmp_wall += wall
        lmp_rss = max(lmp_rss, rss)
        forces.append(np.loadtxt(os.path.join(w, "ph%d.f" % k), skiprows=9)[:, 1:])
    t["forces (lmp)"] = lmp_wall
    t1 = time.perf_counter()
    ph.forces = forces
    ph.produce_force_constants()
    t["force constants"] = time.perf_counter() - t1
    pts, segs = fcc_path_points()
    pmat = np.array([[0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])  # primitive vectors / a, rows
    red = {k: pmat @ np.array(v, float) for k, v in pts.items()}  # reduced in the primitive reciprocal basis
    paths = [np.array([red[a] + (red[b] - red[a]) * s for s in np.linspace(0, 1, 20)]) for a, b in segs]
    t2 = time.perf_counter()
    ph.run_band_structure(paths)
    freqs = ph.get_band_structure_dict()["frequencies"]
    t["band path (200 points)"] = time.perf_counter() - t2
    t["total"] = time.perf_counter() - t0
    ends = {}
    for (a, b), f in zip(segs, freqs):
        ends.setdefault(a, np.sort(f[0]))
        ends.setdefault(b, np.sort(f[-1]))
    return t, self_rss_mib(), lmp_rss, len(scs), ends


def cg_ends(csv):
    import csv as c
    ends = {}
    for r in c.DictReader(open(csv)):
        if r["label"]:
            ends.setdefault(r["label"], []).append(float(r["frequency_THz"]))
    return {k: np.sort(v[:3]) for k, v in ends.items()}


def bench_ld(args):
    cells = 10
    fd = cg_lattice_dynamics(args, cells, "fd")
    an = cg_lattice_dynamics(args, cells, "analytic")
    print("\n## Lattice dynamics: Cu (EAM Cu_u3), 10x10x10 conventional cells = 4000 atoms, 200-point fcc path\n")
    print("| code | what | wall (s) | peak RSS (MiB) |")
    print("|---|---|---|---|")
    print("| cg-dispersion | finite displacements: 6 LAMMPS force evaluations (embedded), sum rule, 200 points, CSV + HDF5 | %.2f | %.0f |"
          % (fd[0], fd[1]))
    print("| cg-dispersion | analytic force constants (cg-body's EAM linearization), 200 points | %.2f | %.0f |" % (an[0], an[1]))
    mine = cg_ends(os.path.join(args.work, "ld_fd.csv"))
    devs = []
    for symmetry in (False, True):
        sys.stdout.flush()
        # each phonopy configuration in its own process, so that its peak memory is its own
        p = subprocess.run([sys.executable, __file__, "--bin", args.bin, "--work", args.work, "--phonopy", "1" if symmetry else "0"],
                           capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(p.stderr)
        print(p.stdout.rstrip())
        ends = np.load(os.path.join(args.work, "phonopy_ends_%d.npz" % symmetry))
        devs.append(max(np.max(np.abs(ends[k] - mine[k]) / ends[k]) for k in ends.files if k != "G"))
    print("\nmax relative difference of the frequencies at X, W, K, L, U, cg-dispersion (finite displacements) vs phonopy: "
          "%.2e (is_symmetry=False), %.2e (default)" % tuple(devs))


def phonopy_row(args, symmetry):
    t, py_rss, lmp_rss, ndisp, ends = phonopy_lattice_dynamics(args, 10, symmetry)
    np.savez(os.path.join(args.work, "phonopy_ends_%d.npz" % symmetry), **ends)
    name = "phonopy %s%s" % (phonopy_version(), "" if symmetry else ", is_symmetry=False")
    print("| %s | Phonopy(): supercell%s | %.2f | |" % (name, " and its symmetry (spglib)" if symmetry else "", t["init"]))
    print("| | %d displacement(s) | %.2f | |" % (ndisp, t["displacements"]))
    print("| | forces: `lmp` run 0 per displaced supercell (process start included) | %.2f | %.0f (lmp) |" % (t["forces (lmp)"], lmp_rss))
    print("| | produce_force_constants (full 4000 x 4000 x 3 x 3) | %.2f | |" % t["force constants"])
    print("| | run_band_structure, 10 segments x 20 points | %.2f | |" % t["band path (200 points)"])
    print("| | total | %.2f | %.0f (python) |" % (t["total"], py_rss))


def phonopy_version():
    import phonopy
    return phonopy.__version__


# ---------------------------------------------------------------------------------------------
# 2. SED of a 32,000-atom, 1001-frame trajectory
def numpy_sed(traj, qs, segments=4):
    """The SED as a NumPy user writes it: all velocities in memory, v(q,t) by matrix products over
    the atoms (reference positions of frame 0), |FFT_t|^2 per Cartesian component (Hann,
    `segments` Welch segments), the highest peak per component."""
    with h5py.File(traj, "r") as f:
        v = f["particles/all/velocity/value"][()]          # frames x N x 3
        x0 = f["particles/all/position/value"][0]
        t = f["particles/all/velocity/time"][()]
    dt = t[1] - t[0]
    E = np.exp(-1j * (x0 @ qs.T))                        # N x P
    F = v.shape[0]
    M = F // segments
    win = np.hanning(M)
    peaks = np.zeros((len(qs), 3))
    for c in range(3):
        vq = v[:, :, c] @ E                               # F x P
        P = np.zeros((M, len(qs)))
        for s in range(segments):
            P += np.abs(np.fft.fft(vq[s * M:(s + 1) * M] * win[:, None], axis=0)) ** 2
        Pf = P[1:M // 2] + P[::-1][:M // 2 - 1]
        om = 2 * np.pi * np.arange(1, M // 2) / (M * dt)
        peaks[:, c] = om[np.argmax(Pf, axis=0)]
    return peaks


def bench_sed(args):
    w, n = args.work, args.sed_cells
    with open(os.path.join(w, "md32k.toml"), "w") as f:
        f.write('units = "lj"\nmasses = [1.0]\n[lattice]\nstyle = "fcc"\ndensity = 1.09\nreplicate = [%d, %d, %d]\n'
                '[potential]\nstyle = "lj/cut"\nepsilon = 1.0\nsigma = 1.0\ncutoff = 2.5\n'
                '[run]\ntemperature = 0.005\nensemble = "langevin"\ndamping = 10.0\ntimestep = 0.005\n'
                'equilibration_steps = 500\nproduction_steps = 5000\nsample_every = 5\nseed = 31\n' % (n, n, n))
    traj = os.path.join(w, "traj32k.h5")
    if not os.path.exists(traj):
        md = timed([os.path.join(args.bin, "cg-md"), "-q", "-c", "md32k.toml", "-o", traj], w)
        print("\n(cg-md: %d atoms, 5500 steps, 1001 frames in %.0f s; %.2f GB)" % (4 * n ** 3, md[0], os.path.getsize(traj) / 1e9))
    with open(os.path.join(w, "sed.toml"), "w") as f:
        f.write('[path]\nlattice = "fcc"\n[source.sed]\nkind = "sed"\ntrajectory = "%s"\nsegments = 4\n' % traj)
    wall, rss, _ = timed([os.path.join(args.bin, "cg-dispersion"), "-q", "-c", "sed.toml", "-o", "sed.csv", "--no-figure",
                          "--no-band-yaml"], w)
    with h5py.File(os.path.join(w, "sed.h5"), "r") as f:
        qs = f["sources/sed/q"][()]
        mine = f["sources/sed/omega"][()]
    r0 = self_rss_mib()
    t0 = time.perf_counter()
    peaks = numpy_sed(traj, qs)
    npw = time.perf_counter() - t0
    nprss = self_rss_mib()
    # agreement where the Cartesian components are the branches: [100] (G-X) points, in units of
    # the frequency resolution 2 pi / T_segment (NumPy's argmax is quantized to it)
    with h5py.File(traj, "r") as f:
        t = f["particles/all/velocity/time"][()]
    res = 2 * np.pi / ((len(t) // 4) * (t[1] - t[0]))
    gx = [i for i, q in enumerate(qs) if abs(q[1]) < 1e-12 and abs(q[2]) < 1e-12]
    dev = np.max(np.abs(np.sort(peaks[gx], axis=1) - np.sort(mine[gx], axis=1))) / res if gx else float("nan")
    print("\n## Spectral energy density: fcc LJ, %d atoms, 1001 frames, %d commensurate path points\n" % (4 * n ** 3, len(qs)))
    print("| code | what | wall (s) | peak RSS (MiB) |")
    print("|---|---|---|---|")
    print("| cg-dispersion (sed) | two streaming passes, FFTW of the cell grid per frame, mode projection, 4 Welch segments, Lorentzian fits | %.2f | %.0f |"
          % (wall, rss))
    print("| NumPy | all velocities in memory, v(q,t) by matrix products, numpy.fft, peak per Cartesian component | %.2f | %.0f (from %.0f) |"
          % (npw, nprss, r0))
    print("\nG-X points: max |peak difference| (NumPy argmax vs cg-dispersion fits) = %.2f resolution bins (2 pi/T_segment = %.3g)"
          % (dev, res))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--sed-cells", type=int, default=20)
    ap.add_argument("--only", choices=["ld", "sed"], default=None)
    ap.add_argument("--phonopy", choices=["0", "1"], default=None, help="internal: one phonopy row")
    args = ap.parse_args()
    args.bin, args.work = os.path.abspath(args.bin), os.path.abspath(args.work)
    if args.phonopy is not None:
        phonopy_row(args, args.phonopy == "1")
        return
    print("# cg-dispersion benchmarks (%s, %d cores, load average %.2f at start)" % (time.strftime("%Y-%m-%d %H:%M"), os.cpu_count(),
                                                                                os.getloadavg()[0]))
    if args.only in (None, "ld"):
        bench_ld(args)
    if args.only in (None, "sed"):
        bench_sed(args)


if __name__ == "__main__":
    main()
