"""Configurations of one wave of the stress-fields workflow.
  wave.py md M STRAIN            cg-md spec: md.toml plus displace_atoms u_x = A sin(2 pi M x / L)
  wave.py pd M STRAIN BODY.h5    cg-pd config: the same displacement of the body's nodes, 0 steps,
                                 the stress field with the kernel and grid of density.toml
The amplitude is A = STRAIN / k (strain amplitude k A = STRAIN); M = 0 is the undisplaced state."""
import math
import sys

A_LAT, CELLS = 1.5496, 128
GRID = [2 * CELLS, 8, 8]  # two points per cell and axis: density.toml's grid
L = A_LAT * CELLS
kind, m, strain = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
k = 2 * math.pi * m / L
amp = strain / k if m > 0 else 0.0
if kind == "md":
    base = open("md.toml").read()
    print(base)
    if m > 0:
        print("[lammps]")
        print('commands = ["variable ux atom %.17g*sin(%.17g*x)", "displace_atoms all move v_ux 0 0 units box"]' % (amp, k))
else:
    print('[body]\nsource = "body_h5"\nfile = "%s"' % sys.argv[4])
    print("[run]\nsteps = 0\ncontact = false")
    stem = sys.argv[4].rsplit("/", 1)[-1][:-len(".h5")]
    print('[output]\nstress_field = "pd_%s.stress.h5"' % stem)
    print('[stress_field]\ngrid = %s\nnormalize = "grid"\nkernel.type = "quartic_sphere"\nkernel.radius = %.17g' % (GRID, A_LAT))
    if m > 0:
        print("[initial_displacement]\namplitude = [%.17g, 0, 0]\nwavevector = [%.17g, 0, 0]" % (amp, k))
