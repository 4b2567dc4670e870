# Shared rules for the workflows: each stage is one tool reading the previous stage's file.
# Override BIN to use installed tools: make BIN=/usr/local/bin
.DEFAULT_GOAL := all
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
BIN ?= $(ROOT)/build/release/bin
MPIRUN ?=
OUT ?= out

export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

$(OUT):
	mkdir -p $@

$(OUT)/traj.h5: md.toml | $(OUT)
	$(MPIRUN) $(BIN)/cg-md -q -c md.toml -o $@

.PHONY: clean
clean:
	rm -rf $(OUT)
