# Field-by-field validation of the PD stress against the atoms (issue 18, item 4): the same
# long-wave sinusoidal displacement u_x = A sin(k x) imposed at T = 0, without relaxation, on
#   - the atoms (embedded LAMMPS, `displace_atoms` with an atom-style variable; cg-density's Hardy
#     stress with a quartic kernel of radius R = a, the body's node spacing, on a grid of two points per
#     cell and axis: density.toml says why), and
#   - the coarse-grained bodies of the same crystal (the atomistic body, its homogenization on one
#     node per cubic cell, that body rescaled to twice the horizon; cg-pd's stress field nu with
#     the same kernel on the same grid),
# for k = 2 pi m / L, m in MODES. Stresses are taken relative to the undisplaced state of each
# source; the deviation max |nu - sigma| over the grid, relative to the atoms' stress amplitude,
# is tabulated against k delta (out/deviation.csv, out/summary.txt, out/summary.json) and drawn
# (out/stress_field_deviation.png, out/stress_field_profile.png).
# and (issue 18, the second comparison) a slab of the same crystal pressed by a spherical indenter
# (LAMMPS fix indent sphere, K (R - r)^2), both relaxed at each depth: the atoms by LAMMPS'
# `minimize` (FIRE, along the loading path of INDENT_DEPTHS), their homogenized body (one node per
# cubic cell) and its atomistic body by cg-pd's FIRE static solver with the same indenter; the
# force-depth curves, the atoms' Hardy stress beside the body's nu (each minus its relaxed slab's)
# at the first depth beyond three node spacings, and the norms of their differences at every depth
# (out/indent/summary.txt, summary.json, indent_force_depth.png, indent_stress_fields.png; indent.py
# says how the two are set up alike). INDENT_DEPTHS is the loading path: changing it needs a clean.
#   make                   both comparisons      make MODES="1 2"   some waves
#   make waves             the waves only        make indent        the indentation only
#   make indent INDENT_CELLS="12 12 6" INDENT_DEPTHS=5 OUT=small   a thinner slab, one depth (the test's)
MODES ?= 1 2 3 4 8 16
BODIES = body homogenized rescaled
STRAIN ?= 1e-4
WAVES = 0 $(MODES)
FIELDS = $(foreach m,$(WAVES),$(OUT)/wave$(m)/density.h5 $(foreach b,$(BODIES),$(OUT)/wave$(m)/pd_$(b).stress.h5))
# common.mk's summary rule runs compare.py on the fields instead of summary.py.
SUMMARY_DEPS = $(FIELDS) compare.py
SUMMARY_COMMAND = $(PYTHON) compare.py $(OUT) "$(MODES)" $(STRAIN)
include ../common.mk

all: $(OUT)/summary.txt $(OUT)/indent/summary.txt
waves: $(OUT)/summary.txt
indent: $(OUT)/indent/summary.txt
.PHONY: all waves indent

# The undisplaced fields of every source (m = 0).
$(OUT)/wave0/traj.h5: $(OUT)/traj.h5
	mkdir -p $(@D) && cp $< $@

# The atoms under the wave: cg-md with the wave's displace_atoms commands.
$(OUT)/wave%/traj.h5: md.toml wave.py | $(OUT)
	mkdir -p $(@D)
	$(PYTHON) wave.py md $* $(STRAIN) > $(@D)/md.toml
	$(BIN)/cg-md $(Q) -c $(@D)/md.toml -o $@

$(OUT)/wave%/density.h5: $(OUT)/wave%/traj.h5 density.toml
	$(BIN)/cg-density $< $(Q) -c $(abspath density.toml) --set statistics.per_atom=false -o $@

# The bodies under the same wave (cg-pd, 0 steps, the stress field on the density grid).
$(OUT)/wave%/pd_body.stress.h5: $(OUT)/body.h5 wave.py
	mkdir -p $(@D) && $(PYTHON) wave.py pd $* $(STRAIN) $(abspath $<) > $(@D)/pd_body.toml
	cd $(@D) && $(BIN)/cg-pd $(Q) -c pd_body.toml -o pd_body.h5
$(OUT)/wave%/pd_homogenized.stress.h5: $(OUT)/homogenized.h5 wave.py
	mkdir -p $(@D) && $(PYTHON) wave.py pd $* $(STRAIN) $(abspath $<) > $(@D)/pd_homogenized.toml
	cd $(@D) && $(BIN)/cg-pd $(Q) -c pd_homogenized.toml -o pd_homogenized.h5
$(OUT)/wave%/pd_rescaled.stress.h5: $(OUT)/rescaled.h5 wave.py
	mkdir -p $(@D) && $(PYTHON) wave.py pd $* $(STRAIN) $(abspath $<) > $(@D)/pd_rescaled.toml
	cd $(@D) && $(BIN)/cg-pd $(Q) -c pd_rescaled.toml -o pd_rescaled.h5

.SECONDARY: $(FIELDS) $(WAVES:%=$(OUT)/wave%/traj.h5)

# Spherical indentation. IND/atomsD: the atoms relaxed at depth D (LAMMPS prints the indenter's
# force to force.txt); IND/bodyD: the homogenized body relaxed at D (thermo.csv: the indenter's
# force; stress.h5: nu on the body's grid).
INDENT_CELLS ?= 12 12 8
INDENT_R ?= 6
INDENT_K ?= 1
INDENT_DEPTHS ?= 1 2 3 4 5 5.5
IND = $(OUT)/indent
# INDENT_ATOMISTIC = yes: also the atomistic body (cg-body's, one node per atom, the atoms' own
# bonds; IND/atbodyD), which separates the coarse-graining from the machinery (indenter, FIRE).
INDENT_ATOMISTIC ?= yes
# Depth 0 (the indenter just above the surface): each source's relaxed slab, whose stress (the
# surface stress) is subtracted from the fields compared.
INDENT_FIELDS = $(foreach d,0 $(INDENT_DEPTHS),$(IND)/atoms$(d)/density.h5 $(IND)/body$(d)/stress.h5 \
                  $(if $(INDENT_ATOMISTIC),$(IND)/atbody$(d)/stress.h5))

$(IND)/traj.h5: indent.py | $(OUT)
	mkdir -p $(@D) && $(PYTHON) indent.py md0 "$(INDENT_CELLS)" > $(@D)/md.toml
	$(BIN)/cg-md $(Q) -c $(@D)/md.toml -o $@
$(IND)/density.h5: $(IND)/traj.h5
	$(BIN)/cg-density $< $(Q) --set fields.stress=false --set fields.kinetic=false -o $@
$(IND)/body.h5: $(IND)/density.h5 $(IND)/traj.h5
	$(BIN)/cg-body $< --trajectory $(IND)/traj.h5 $(Q) -o $@
$(IND)/homogenized.h5: $(IND)/body.h5 homogenize.toml
	$(BIN)/cg-homogenize $< $(Q) -c $(abspath homogenize.toml) -o $@

$(IND)/atoms%/traj.h5: indent.py | $(OUT)
	mkdir -p $(@D) && $(PYTHON) indent.py md "$(INDENT_CELLS)" $(INDENT_R) $(INDENT_K) "$(INDENT_DEPTHS)" $* $(abspath $(@D))/force.txt > $(@D)/md.toml
	$(BIN)/cg-md $(Q) -c $(@D)/md.toml -o $@
$(IND)/atoms%/density.h5: $(IND)/atoms%/traj.h5 indent.py
	$(PYTHON) indent.py density "$(INDENT_CELLS)" > $(@D)/density.toml
	$(BIN)/cg-density $< $(Q) -c $(abspath $(@D))/density.toml -o $@
$(IND)/body%/stress.h5: $(IND)/homogenized.h5 indent.py
	mkdir -p $(@D) && $(PYTHON) indent.py pd "$(INDENT_CELLS)" $(INDENT_R) $(INDENT_K) $* $(abspath $<) > $(@D)/pd.toml
	cd $(@D) && $(BIN)/cg-pd $(Q) -c pd.toml -o pd.h5

$(IND)/atbody%/stress.h5: $(IND)/body.h5 indent.py
	mkdir -p $(@D) && $(PYTHON) indent.py pd "$(INDENT_CELLS)" $(INDENT_R) $(INDENT_K) $* $(abspath $<) > $(@D)/pd.toml
	cd $(@D) && $(BIN)/cg-pd $(Q) -c pd.toml -o pd.h5

$(IND)/summary.txt: $(INDENT_FIELDS) indent_compare.py
	$(PYTHON) indent_compare.py $(IND) "$(INDENT_CELLS)" $(INDENT_R) $(INDENT_K) "$(INDENT_DEPTHS)" > $@.tmp && mv $@.tmp $@
	@cat $@

.SECONDARY: $(foreach d,0 $(INDENT_DEPTHS),$(IND)/atoms$(d)/traj.h5) $(INDENT_FIELDS)
