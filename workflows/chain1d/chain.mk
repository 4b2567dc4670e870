# One chain of workflows/chain1d (CHAIN = harmonic | lj, OUT = its folder): the stages of
# ../common.mk, then three homogenized bodies (two atoms per node, the default spacing; averaging
# regions of two spacings), six
# rescaled ones and their PD runs. (Variables used in ../common.mk's prerequisites are set
# before including it.)
MD_TOML = md-$(CHAIN).toml
WEIGHTINGS = tophat cosine cubic_spline
HORIZONS = 4 8
HOMS = $(WEIGHTINGS:%=$(OUT)/hom-%.h5)
RESS = $(foreach w,$(WEIGHTINGS),$(foreach h,$(HORIZONS),$(OUT)/res-$(w)-$(h).h5))
PDS = $(patsubst $(OUT)/res-%,$(OUT)/pd-%,$(RESS))
# dispersion: the MD, the atomistic body, every homogenized and rescaled body, one PD run
DISPERSION_DEPS = $(OUT)/traj.h5 $(OUT)/body.h5 $(HOMS) $(RESS) $(OUT)/pd-cosine-8.h5
SUMMARY_DEPS = $(OUT)/dispersion.csv $(PDS) ../summary.py
include ../common.mk

# the stem of res-<weighting>-<horizon>
weighting = $(firstword $(subst -, ,$(1)))
horizon = $(lastword $(subst -, ,$(1)))

# averaging regions of two node spacings (each atom shared by four nodes: the weightings differ)
REGION_harmonic = 4.0
REGION_lj = 4.48
$(OUT)/hom-%.h5: $(OUT)/body.h5
	$(BIN)/cg-homogenize $< $(Q) --set weighting.kind=$* --set weighting.region=$(REGION_$(CHAIN)) -o $@

.SECONDEXPANSION:
$(OUT)/res-%.h5: $(OUT)/hom-$$(call weighting,$$*).h5
	$(BIN)/cg-rescale $< $(Q) --set horizon=$(call horizon,$*) -o $@

$(OUT)/pd-%.h5: $(OUT)/res-%.h5 $(PD_TOML)
	cd $(OUT) && $(BIN)/cg-pd res-$*.h5 $(Q) -c $(abspath $(PD_TOML)) -o pd-$*.h5

summary: $(OUT)/summary.txt
.PHONY: summary
