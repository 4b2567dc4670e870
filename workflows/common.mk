# Shared rules of the workflows: each stage is one tool reading the previous stage's file, so a
# stage reruns alone when its input or configuration changes.
#   make            the whole chain          make BIN=/usr/local/bin    installed tools
#   make MPIRUN="mpirun -np 2"   MD and densities on 2 ranks
.DEFAULT_GOAL := all
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
BIN ?= $(ROOT)/build/release/bin
MPIRUN ?=
OUT ?= out
Q ?= -q

export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

$(OUT):
	mkdir -p $@

# 1. atomistic trajectory
$(OUT)/traj.h5: md.toml | $(OUT)
	$(MPIRUN) $(BIN)/cg-md $(Q) -c md.toml -o $@

# 2. per-atom statistics and Hardy fields
$(OUT)/density.h5: $(OUT)/traj.h5 density.toml
	$(MPIRUN) $(BIN)/cg-density $< $(Q) -c density.toml -o $@

# 3. the statistical PD body (the potential comes from the trajectory)
$(OUT)/body.h5: $(OUT)/density.h5 $(OUT)/traj.h5
	$(BIN)/cg-body $< --trajectory $(OUT)/traj.h5 $(Q) -o $@

# 4. homogenized on the grid of homogenize.toml
$(OUT)/homogenized.h5: $(OUT)/body.h5 homogenize.toml
	$(BIN)/cg-homogenize $< $(Q) -c homogenize.toml -o $@

# 5. rescaled horizon, and the standard PD parameters at that horizon
$(OUT)/rescaled.h5 $(OUT)/parameters.toml &: $(OUT)/homogenized.h5 rescale.toml
	$(BIN)/cg-rescale $< $(Q) -c rescale.toml --parameters $(OUT)/parameters.toml -o $(OUT)/rescaled.h5

.PHONY: clean
clean:
	rm -rf $(OUT)
