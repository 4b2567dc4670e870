# LAMMPS' peri/pmb projectile deck (examples/peri/in.peri.pmb: a rigid sphere at 100 m/s into a
# brittle cylinder) run by `lmp` and by cg-pd on the same target, compared row by row.
#   make                    the whole 1000 steps      make STEPS=300    a shorter run
SUMMARY_DEPS = $(OUT)/log.lammps $(OUT)/projectile.h5 $(OUT)/thermo.csv compare.py
SUMMARY_COMMAND = $(PYTHON) compare.py $(OUT)
include ../common.mk
EXAMPLE ?= /usr/share/lammps/examples/peri/in.peri.pmb
STEPS ?= 1000
LMP ?= lmp

all: $(OUT)/summary.txt
.PHONY: all

$(OUT)/target.data: target.in | $(OUT)
	cd $(OUT) && $(LMP) -in $(abspath target.in) -log none -screen none

# The deck as LAMMPS ships it, printing kinetic energy and summed damage, run for STEPS steps.
$(OUT)/in.pmb: $(EXAMPLE) | $(OUT)
	sed -e 's/^thermo .*/compute ke all ke\ncompute dsum all reduce sum c_1\nthermo_style custom step c_ke c_dsum\nthermo_modify format float %.17g\nthermo 100/' \
	    -e 's/^run .*/run $(STEPS)/' $< > $@

$(OUT)/log.lammps: $(OUT)/in.pmb $(OUT)/target.data
	cd $(OUT) && $(LMP) -in in.pmb -log log.lammps -screen none

# (thermo.csv is written by the same run; see ../common.mk on grouped targets)
$(OUT)/projectile.h5: projectile.toml $(OUT)/target.data
	cd $(OUT) && $(BIN)/cg-pd $(Q) -c $(abspath projectile.toml) --set run.steps=$(STEPS) -o projectile.h5
$(OUT)/thermo.csv: $(OUT)/projectile.h5 ;
