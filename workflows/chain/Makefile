# 1D harmonic chain (mu = M = h = 1): MD -> densities -> body -> homogenized (h' = 2h)
# -> rescaled (delta' = 8) -> cg-pd (1D, the body's own bonds, Langevin at the MD temperature).
# out/parameters.toml: EA (= mu h at T -> 0) and the long-wave speed (= h sqrt(mu/M) = 1), kept
# by every stage.
include ../common.mk

all: $(OUT)/pd.h5
.PHONY: all

# 6. PD dynamics of the coarse-grained chain
$(OUT)/pd.h5: $(OUT)/rescaled.h5 pd.toml
	cd $(OUT) && $(BIN)/cg-pd $(Q) -c ../pd.toml -o pd.h5

# 7. dispersion of every stage against the chain's lattice dynamics (not part of `all`: needs
#    matplotlib for the figure): table on stdout, out/dispersion.{csv,h5,png}, band.yaml per source
dispersion: $(OUT)/dispersion.csv
.PHONY: dispersion
$(OUT)/dispersion.csv: $(OUT)/traj.h5 $(OUT)/body.h5 $(OUT)/homogenized.h5 $(OUT)/rescaled.h5 dispersion.toml
	$(BIN)/cg-dispersion $(Q) -c dispersion.toml --set source.atoms.trajectory=$(OUT)/traj.h5 \
	  --set source.md.trajectory=$(OUT)/traj.h5 --set source.body.file=$(OUT)/body.h5 \
	  --set source.homogenized.file=$(OUT)/homogenized.h5 --set source.rescaled.file=$(OUT)/rescaled.h5 -o $@
