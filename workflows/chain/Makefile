# 1D harmonic chain (mu = M = h = 1): MD -> densities -> body -> homogenized (h' = 2h)
# -> rescaled (delta' = 8). out/parameters.toml: EA (= mu h at T -> 0) and the long-wave speed
# (= h sqrt(mu/M) = 1), kept by every stage.
include ../common.mk

all: $(OUT)/rescaled.h5
.PHONY: all
