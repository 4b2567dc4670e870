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
  std::vector<Curve> curves;           // in source-name order
  std::optional<Comparison> comparison;
  std::vector<std::string> inputs;     // files read (for provenance)
};

DispersionResult run_dispersion(const Config& cfg);

// The kinds of source and the keys each takes (for --help and docs).
std::string sources_help();

}  // namespace cg::dispersion
