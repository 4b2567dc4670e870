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
