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
#   make                   all modes        make MODES="1 2"   some
MODES ?= 1 2 3 4 8 16
BODIES = body homogenized rescaled
STRAIN ?= 1e-4
WAVES = 0 $(MODES)
FIELDS = $(foreach m,$(WAVES),$(OUT)/wave$(m)/density.h5 $(foreach b,$(BODIES),$(OUT)/wave$(m)/pd_$(b).stress.h5))
# common.mk's summary rule runs compare.py on the fields instead of summary.py.
SUMMARY_DEPS = $(FIELDS) compare.py
SUMMARY_COMMAND = $(PYTHON) compare.py $(OUT) "$(MODES)" $(STRAIN)
include ../common.mk

all: $(OUT)/summary.txt
.PHONY: all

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
