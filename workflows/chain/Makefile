# 1D harmonic chain: MD -> ... (stages are added as their tools land)
include ../common.mk

all: $(OUT)/traj.h5
.PHONY: all
