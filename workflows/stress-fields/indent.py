"""Configurations of the spherical-indentation comparison of the stress-fields workflow.
  indent.py md0 CELLS                     cg-md spec of the reference slab (T = 0 crystal, no motion)
  indent.py md CELLS R K DEPTHS D FORCE   cg-md spec of the slab relaxed under the indenter at depth D,
                                          after the depths of DEPTHS below D (the loading path); LAMMPS
                                          prints the indenter's force and energy to the file FORCE
  indent.py pd CELLS R K D BODY.h5        cg-pd config: the body relaxed by FIRE under the indenter at D
  indent.py density CELLS                 cg-density config of the indented atoms (the body's grid)
CELLS = "nx ny nz" cubic cells of fcc LJ (a = 1.5496, lj/cut 2.5), periodic in x and y. The slab's
material region is z in [-a/4, (nz - 1/4) a]: atoms on layers z = 0, a/2, ..., one layer per a/2,
the homogenized body's nodes at z = a/4, 5a/4, ..., one per a; so both discretizations are midpoint
samplings of the same region, whose top z_s = (nz - 1/4) a is the surface the depth is taken from:
the indenter centre is at (Lx/2, Ly/2, z_s + R - D). The bottom cubic cell z < 3a/4 is held fixed
(two atomic layers, one node layer). Indenter: LAMMPS fix indent sphere, force K (R - r)^2 per atom,
and in cg-pd the force density K n (R - r)^2 with n = 4/a^3 the atoms' number density, so that the
same material feels the same force. The indented atoms run in a box 2a taller than the material (free
surface, no atom lost to pile-up); the stress grid has the body's spacing a/2 and 4 extra planes above.
"""
import sys

A = 1.5496
N_ATOM = 4 / A**3  # atoms per volume
LJ = "[potential]\nstyle = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0\ncutoff = 2.5\n"
EXTRA_PLANES = 4  # grid planes above the material (a/2 each) in the indented atoms' box


def cells(s):
    c = [int(v) for v in s.split()]
    if len(c) != 3 or min(c) < 2:
        raise SystemExit("indent.py: CELLS must be three integers >= 2")
    return c


def grid(c):
    return [2 * c[0], 2 * c[1], 2 * c[2]]


def md_base(c, top):
    z_lo = -0.25 * A
    return (f'# fcc LJ slab of {c[0]} x {c[1]} x {c[2]} cubic cells, periodic in x, y, free in z (indent.py)\n'
            f'units = "lj"\nmasses = [1.0]\n[lattice]\nstyle = "fcc"\nconstant = {A}\nreplicate = {c}\n{LJ}'
            '[run]\ntemperature = 0.0\nensemble = "nve"\ntimestep = 0.005\nequilibration_steps = 0\nproduction_steps = 0\n'
            '[lammps]\ncommands = [\n'
            f'  "change_box all z final {z_lo:.17g} {top:.17g} boundary p p f units box",\n')


def surface(c):
    return (c[2] - 0.25) * A


def main():
    kind = sys.argv[1]
    c = cells(sys.argv[2])
    if kind == "md0":
        print(md_base(c, surface(c)).rstrip(",\n") + "\n]")
    elif kind == "md":
        R, K = float(sys.argv[3]), float(sys.argv[4])
        depths = sorted(float(d) for d in sys.argv[5].split())
        D, force = float(sys.argv[6]), sys.argv[7]
        zs = surface(c)
        out = md_base(c, zs + EXTRA_PLANES * A / 2)
        cmds = [f"region cg_bottom block INF INF INF INF INF {0.75 * A:.17g} units box",
                "group cg_bottom region cg_bottom", "fix cg_hold cg_bottom setforce 0.0 0.0 0.0",
                "min_style fire", "minimize 0.0 1e-6 100000 1000000"]
        for d in [d for d in depths if d < D] + [D]:
            cmds += [f"fix cg_ind all indent {K:.17g} sphere {c[0] * A / 2:.17g} {c[1] * A / 2:.17g} "
                     f"{zs + R - d:.17g} {R:.17g} units box", "fix_modify cg_ind energy yes",
                     "minimize 0.0 1e-6 100000 1000000"]
        cmds.append(f'print "{D:.17g} $(f_cg_ind[1]:%.17g) $(f_cg_ind[2]:%.17g) $(f_cg_ind[3]:%.17g) $(f_cg_ind:%.17g)" '
                    f'file {force} screen no')
        out += "".join(f"  '{x}',\n" for x in cmds)  # TOML literal strings: the print's quotes stay
        print(out.rstrip(",\n") + "\n]")
    elif kind == "pd":
        R, K, D, body = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), sys.argv[6]
        zs = surface(c)
        print(f'[body]\nsource = "body_h5"\nfile = "{body}"')
        print("[run]\nsteps = 0\ncontact = false\nensemble = \"nve\"")
        print("[static]\nrelative_tolerance = 1e-8")
        print(f"[indenter]\ncenter = [{c[0] * A / 2:.17g}, {c[1] * A / 2:.17g}, {zs + R - D:.17g}]\n"
              f"radius = {R:.17g}\nk = {K * N_ATOM:.17g}")
        print(f"[boundary.bottom]\nkind = \"fixed\"\nlo = [-1e9, -1e9, -1e9]\nhi = [1e9, 1e9, {0.75 * A:.17g}]")
        print('[output]\nthermo = "thermo.csv"\nstress_field = "stress.h5"')
        print(f'[stress_field]\ngrid = {grid(c)}\nnormalize = "analytic"\nkernel.type = "quartic_sphere"\nkernel.radius = {A}')
    elif kind == "density":
        g = grid(c)
        g[2] += EXTRA_PLANES
        print(f'[kernel]\ntype = "quartic_sphere"\nradius = {A}\n[grid]\nshape = {g}\nnormalize = "analytic"\n'
              "[fields]\nkinetic = false\n[statistics]\nper_atom = false")
    else:
        raise SystemExit("indent.py: md0 | md | pd | density")


if __name__ == "__main__":
    main()
