# 1D chains, the test bed of the theory: a harmonic chain (mu = M = h = 1) and a Lennard-Jones
# chain, each MD -> densities -> body -> homogenized with three weighting functions (node spacing
# 2) -> rescaled to two horizons (4 and 8) -> cg-pd runs (1D, the bodies' own bonds) ->
# dispersion of every stage against the chain's lattice dynamics (figure) -> summary.
#   make                        both chains           make CHAINS=harmonic    one
#   make -j2                    the chains side by side
CHAINS ?= harmonic lj
OUT ?= out
.DEFAULT_GOAL := all
all: $(CHAINS:%=$(OUT)/%/summary.txt)
	@cat $^
.PHONY: all clean

$(OUT)/%/summary.txt: FORCE
	@$(MAKE) --no-print-directory -f chain.mk CHAIN=$* OUT=$(OUT)/$* summary
FORCE:
.PHONY: FORCE

clean:
	rm -rf $(OUT)
