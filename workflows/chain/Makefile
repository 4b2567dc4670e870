# 1D harmonic chain (mu = M = h = 1): MD -> densities -> body -> homogenized (h' = 2h)
# -> rescaled (delta' = 8) -> cg-pd (1D, the body's own bonds, Langevin at the MD temperature).
# out/parameters.toml: EA (= mu h at T -> 0) and the long-wave speed (= h sqrt(mu/M) = 1), kept
# by every stage. `make dispersion`: every stage against the chain's lattice dynamics.
include ../common.mk

all: $(OUT)/pd.h5
.PHONY: all

# dispersion.toml names the sources; their files come from here
DISPERSION_DEPS = $(OUT)/traj.h5 $(OUT)/body.h5 $(OUT)/homogenized.h5 $(OUT)/rescaled.h5
DISPERSION_INPUTS =
DISPERSION_SET = --set source.atoms.trajectory=$(OUT)/traj.h5 --set source.md.trajectory=$(OUT)/traj.h5 \
  --set source.body.file=$(OUT)/body.h5 --set source.homogenized.file=$(OUT)/homogenized.h5 \
  --set source.rescaled.file=$(OUT)/rescaled.h5
dispersion: $(OUT)/dispersion.csv
	@cat $(OUT)/dispersion.txt
.PHONY: dispersion
