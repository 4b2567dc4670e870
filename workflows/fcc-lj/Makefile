# fcc Lennard-Jones crystal at T* = 0.01: MD -> densities -> body -> homogenized on the unit cell
# -> rescaled to horizon 3 -> cg-pd (the body's linearized bonds, Langevin at the MD temperature)
# -> dispersion of every stage against the crystal's lattice dynamics -> summary.
include ../common.mk

all: $(OUT)/summary.txt
.PHONY: all
