# Shared rules of the workflows: each stage is one tool reading the previous stage's file, so a
# stage reruns alone when its input or configuration changes; a rerun with nothing changed does
# nothing; `make -j2` runs independent stages side by side.
#   make                       the whole case          make BIN=/usr/local/bin    installed tools
#   make MPIRUN="mpirun -np 2" MD and densities on 2 ranks
# A stage reads its configuration file when the case has one (md.toml, density.toml, body.toml,
# homogenize.toml, rescale.toml, pd.toml, dispersion.toml), else the tool's built-in defaults;
# <STAGE>_SET adds --set options (e.g. MD_SET = --set run.sample_every=10).
.DEFAULT_GOAL := all
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/..)
BIN ?= $(ROOT)/build/release/bin
MPIRUN ?=
OUT ?= out
Q ?= -q
PYTHON ?= /usr/bin/python3

export OMPI_ALLOW_RUN_AS_ROOT=1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# -c FILE when the case has FILE (given as an absolute path: some stages run inside $(OUT)).
config = $(if $(wildcard $(1)),-c $(abspath $(1)))
# The stages' configuration files (a case may name them otherwise).
MD_TOML ?= md.toml
DENSITY_TOML ?= density.toml
BODY_TOML ?= body.toml
HOMOGENIZE_TOML ?= homogenize.toml
RESCALE_TOML ?= rescale.toml
PD_TOML ?= pd.toml
DISPERSION_TOML ?= dispersion.toml

$(OUT):
	mkdir -p $@

# 1. atomistic trajectory
$(OUT)/traj.h5: $(wildcard $(MD_TOML)) | $(OUT)
	$(MPIRUN) $(BIN)/cg-md $(Q) $(call config,$(MD_TOML)) $(MD_SET) -o $@

# 2. per-atom statistics and Hardy fields
$(OUT)/density.h5: $(OUT)/traj.h5 $(wildcard $(DENSITY_TOML))
	$(MPIRUN) $(BIN)/cg-density $< $(Q) $(call config,$(DENSITY_TOML)) $(DENSITY_SET) -o $@

# 3. the statistical PD body from the densities (the potential comes from the trajectory), or
#    from $(BODY_FROM) (e.g. a trajectory's frame: exact positions)
BODY_FROM ?= $(OUT)/density.h5
BODY_TRAJECTORY ?= $(OUT)/traj.h5
$(OUT)/body.h5: $(BODY_FROM) $(BODY_TRAJECTORY) $(wildcard $(BODY_TOML))
	$(BIN)/cg-body $(BODY_FROM) $(if $(BODY_TRAJECTORY),--trajectory $(BODY_TRAJECTORY)) $(Q) $(call config,$(BODY_TOML)) $(BODY_SET) -o $@

# 4. homogenized on a node grid
$(OUT)/homogenized.h5: $(OUT)/body.h5 $(wildcard $(HOMOGENIZE_TOML))
	$(BIN)/cg-homogenize $< $(Q) $(call config,$(HOMOGENIZE_TOML)) $(HOMOGENIZE_SET) -o $@

# 5. rescaled horizon, and the standard PD parameters at that horizon
#    (one command writes both; a grouped target `&:` would be simpler, but GNU make 4.3's -n
#    does not see a grouped target as remade, and the workflow tests rely on -n)
$(OUT)/rescaled.h5: $(OUT)/homogenized.h5 $(wildcard $(RESCALE_TOML))
	$(BIN)/cg-rescale $< $(Q) $(call config,$(RESCALE_TOML)) $(RESCALE_SET) --parameters $(OUT)/parameters.toml -o $(OUT)/rescaled.h5
$(OUT)/parameters.toml: $(OUT)/rescaled.h5 ;

# 6. PD dynamics of the rescaled body, or of $(PD_BODY) (run in $(OUT): thermo and checkpoint
#    files land there)
PD_BODY ?= rescaled.h5
$(OUT)/pd.h5: $(OUT)/$(PD_BODY) $(wildcard $(PD_TOML))
	cd $(OUT) && $(BIN)/cg-pd $(PD_BODY) $(Q) $(call config,$(PD_TOML)) $(PD_SET) -o pd.h5

# 7. dispersion of the stages against the crystal's lattice dynamics: out/dispersion.{csv,h5,png},
#    a band.yaml per source, the comparison table
DISPERSION_DEPS ?= $(OUT)/traj.h5 $(OUT)/body.h5 $(OUT)/homogenized.h5 $(OUT)/rescaled.h5 $(OUT)/pd.h5
DISPERSION_INPUTS ?= $(DISPERSION_DEPS)
$(OUT)/dispersion.csv: $(DISPERSION_DEPS) $(wildcard $(DISPERSION_TOML))
	$(BIN)/cg-dispersion $(Q) $(call config,$(DISPERSION_TOML)) $(DISPERSION_INPUTS) $(DISPERSION_SET) -o $@ > $(OUT)/dispersion.txt

# 8. the one-screen summary of the case
SUMMARY_DEPS ?= $(OUT)/dispersion.csv $(OUT)/pd.h5 $(ROOT)/workflows/summary.py
SUMMARY_COMMAND ?= $(PYTHON) $(ROOT)/workflows/summary.py $(OUT) --json $(OUT)/summary.json
$(OUT)/summary.txt: $(SUMMARY_DEPS)
	$(SUMMARY_COMMAND) > $@.tmp && mv $@.tmp $@
	@cat $@

.PHONY: clean
clean:
	rm -rf $(OUT)
