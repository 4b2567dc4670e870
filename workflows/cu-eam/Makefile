# EAM copper (Cu_u3, metal units): the MD at 300 K, and the body of the T = 0 crystal (EAM bodies
# are linearized at exact positions) -> homogenized on the cubic cell -> cg-pd (its own bonds,
# Langevin at 300 K) -> dispersion of the MD, the bodies and the PD run against the crystal's
# lattice dynamics -> summary. (EAM bodies carry no pair family: no rescaling.)
PD_BODY = homogenized.h5
BODY_FROM = $(OUT)/traj0.h5
BODY_TRAJECTORY =
DISPERSION_DEPS = $(OUT)/traj.h5 $(OUT)/body.h5 $(OUT)/homogenized.h5 $(OUT)/pd.h5
include ../common.mk

all: $(OUT)/summary.txt
.PHONY: all

# the T = 0 crystal the body is built from (cg-body takes the trajectory's frame: exact positions)
$(OUT)/traj0.h5: md0.toml | $(OUT)
	$(BIN)/cg-md $(Q) -c md0.toml -o $@
