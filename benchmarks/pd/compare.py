"""Summarize benchmarks/pd/run.sh outputs as Markdown (standard library only)."""
import csv, glob, os, re, statistics, sys

out, repeat = sys.argv[1], int(sys.argv[2])
os.chdir(out)


def lammps(log):
    text = open(log).read()
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+)", text).group(1))
    rows = {}
    on = False
    for line in text.splitlines():
        if line.strip().startswith("Step"):
            on = True
            continue
        if line.startswith("Loop time"):
            on = False
        if on:
            f = line.split()
            if len(f) >= 3:
                rows[int(f[0])] = (float(f[1]), float(f[2]))
    return loop, rows


def cgpd(err):
    m = re.search(r"(\d+) steps in ([0-9.eE+-]+) s \(time stepping only; CPU time of all threads(?: over the loop, output included,)? ([0-9.eE+-]+) s\): ([0-9.eE+-]+) directed-bond updates/s; "
                  r"(\d+) nodes, ([0-9.eE+-]+) directed bonds, ([0-9.eE+-]+) bytes per directed bond, ([0-9.eE+-]+) bytes per node",
                  open(err).read())
    return m


def wall(pattern):
    ts = [float(open(f).read().split()[-1]) for f in glob.glob(pattern)]
    return min(ts) if ts else float("nan")


print("| problem | code | cores | process wall (s), best of %d | speed-up (wall) | loop time (s), best of %d | speed-up (loop) |" % (repeat, repeat))
print("|---|---|---|---|---|---|---|")
phys = []
for model in ("pmb", "lps"):
    best = {}
    for np in (1, 2):
        best[("lammps", np)] = min(lammps(l)[0] for l in glob.glob(f"log.{model}.np{np}.*"))
        best[("cg-pd", np)] = min(float(cgpd(e).group(2)) for e in glob.glob(f"cg.{model}.t{np}.*.err"))
        best[("lammps-wall", np)] = wall(f"wall.lmp.{model}.np{np}.*")
        best[("cg-pd-wall", np)] = wall(f"wall.cg.{model}.t{np}.*")
    for np in (1, 2):
        l, c = best[("lammps", np)], best[("cg-pd", np)]
        lw, cw = best[("lammps-wall", np)], best[("cg-pd-wall", np)]
        print(f"| {model} projectile | LAMMPS `lmp` {'serial' if np == 1 else 'mpirun -np 2'} | {np} | {lw:.3f} | | {l:.3f} | |")
        print(f"| {model} projectile | cg-pd OMP_NUM_THREADS={np} | {np} | {cw:.3f} | {lw / cw:.1f}x | {c:.3f} | {l / c:.1f}x |")
    _, lrows = lammps(sorted(glob.glob(f"log.{model}.np1.*"))[0])
    crows = {}
    with open(f"thermo_{model}.csv") as f:
        for r in csv.DictReader(f):
            crows[int(r["step"])] = (float(r["lammps_ke"]), float(r["damage_sum"]), int(r["broken_bonds"]))
    phys.append((model, lrows, crows))

if os.path.exists("load.txt"):
    print()
    print(open("load.txt").read().strip())
print()
print("| problem | step | KE LAMMPS | KE cg-pd | rel. diff | summed damage LAMMPS | cg-pd | rel. diff | broken bonds cg-pd |")
print("|---|---|---|---|---|---|---|---|---|")
for model, lrows, crows in phys:
    for s in sorted(lrows):
        if s == 0 or s not in crows:
            continue
        lk, ld = lrows[s]
        ck, cd, nb = crows[s]
        dd = (cd - ld) / ld if ld else 0.0
        print(f"| {model} | {s} | {lk:.6e} | {ck:.6e} | {(ck - lk) / lk:+.2e} | {ld:.2f} | {cd:.2f} | {dd:+.2e} | {nb} |")

print()
print("| 1M-node block (PMB, horizon 3.0001 spacings) | threads | nodes | directed bonds | wall s / step | CPU s / step (all threads) | directed-bond updates / s (wall) | bytes / directed bond | bytes / node | peak RSS (GB) |")
print("|---|---|---|---|---|---|---|---|---|---|")
for t in (1, 2):
    e = f"block.t{t}.err"
    if not os.path.exists(e):
        continue
    m = cgpd(e)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", open(e).read())
    if m:
        steps, sec = int(m.group(1)), float(m.group(2))
        print(f"| block | {t} | {m.group(5)} | {float(m.group(6)):.4g} | {sec / steps:.3f} | {float(m.group(3)) / steps:.3f} | {float(m.group(4)):.3g} | "
              f"{float(m.group(7)):.1f} | {float(m.group(8)):.0f} | {int(rss.group(1)) / 1e6 if rss else float('nan'):.2f} |")
