# The default case end to end on the tools' built-in defaults (no configuration files): a 256-atom
# fcc Lennard-Jones crystal at T* = 0.1 (cg-md) -> per-atom statistics (cg-density) ->
# statistical body (cg-body) -> homogenized (about one node per cubic cell) -> rescaled to twice
# the horizon -> cg-pd (the body's own bonds, Langevin at the body's temperature) -> dispersion
# of every stage against the crystal's lattice dynamics -> out/summary.txt and out/dispersion.png.
# The README's main command. Only what the statistics need is changed from the defaults: frames
# every 10 steps (201 frames) under a weak thermostat (damping 5: the waves oscillate freely for
# the fluctuation spectra), and a PD run long enough for its fluctuations.
include ../common.mk

MD_SET = --set run.sample_every=10 --set run.damping=5.0
PD_SET = --set run.steps=3000 --set run.dump_every=5

all: $(OUT)/summary.txt
.PHONY: all
