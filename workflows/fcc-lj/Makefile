# fcc LJ: MD -> ... (stages are added as their tools land; see docs/architecture.md)
include ../common.mk

all: $(OUT)/traj.h5
.PHONY: all
