# fcc Lennard-Jones crystal at T* = 0.01: MD -> densities -> body -> homogenized on the unit cell
# -> rescaled to horizon 3 -> cg-pd (the body's linearized bonds, Langevin at the MD temperature).
include ../common.mk

all: $(OUT)/pd.h5
.PHONY: all

# 6. PD dynamics of the coarse-grained body
$(OUT)/pd.h5: $(OUT)/rescaled.h5 pd.toml
	cd $(OUT) && $(BIN)/cg-pd $(Q) -c ../pd.toml -o pd.h5
