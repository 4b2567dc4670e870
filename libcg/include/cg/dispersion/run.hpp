#pragma once
// cg-dispersion's stage function: a configuration (TOML, docs/tools/cg-dispersion.md) names a
// path through the Brillouin zone and one or more sources; each source gives a Curve along the
// path, and an optional [compare] table compares them with a reference source.
//   [path]  lattice (sc bcc fcc chain custom), a, path, points, coordinates, cell, [path.point]
//   [source.NAME] kind = lattice_dynamics | fluctuation | sed | body | closed_form | pd_lattice
//   [compare] reference, k_max
// Every key is validated (and unknown keys refused) before any source is computed.
#include <optional>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/dispersion/dynamics.hpp"
#include "cg/dispersion/output.hpp"
#include "cg/dispersion/path.hpp"

namespace cg::dispersion {

struct DispersionResult {
  BrillouinPath path;
  std::vector<Curve> curves;  // in source-name order
  std::optional<Comparison> comparison;
  std::vector<std::string> inputs;  // files read (for provenance)
};

DispersionResult run_dispersion(const Config& cfg);

// Sources for files given on the command line, as configuration keys ("key=value", for
// Config::apply_override), named after what each file is: a cg-md trajectory gives `atoms`
// (lattice dynamics, analytic force constants of its spec) and `md` (its fluctuations, modal);
// a cg-pd trajectory `pd_run` (modal); a body.h5 a `body` source named by its file's stem (by
// its kind, e.g. atomistic, for body.h5; class_tolerance 1 for a grid body, whose grid is its
// lattice, 0.3 for an atomistic body of a temperature > 0: both periodic up to noise). With `atoms`, the comparison
// takes it as the reference, over |k| <= pi/(8h) when a grid body of node spacing h is among them. Names a
// configuration already uses are kept out.
std::vector<std::string> sources_for_files(const std::vector<std::string>& files, const Config& existing);

}  // namespace cg::dispersion
