#pragma once
// cg-md import: LAMMPS text dumps (dump custom, any column order, .gz) or LAMMPS' own
// `dump h5md` files, plus masses from a LAMMPS data file (or --mass TYPE=M), into the same
// H5MD 1.1 layout that cg-md writes. Frames stream: memory does not grow with frames.
// The potential the dump was made with is recorded (/parameters/potential) when given, as a
// cg::potential TOML table or as LAMMPS' pair_style / pair_coeff lines, so that cg-density
// computes the Hardy stress and cg-body builds a body from the imported trajectory.
#include <filesystem>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/io/provenance.hpp"

namespace cg::md {

struct ImportOptions {
  std::vector<std::string> dumps;
  std::string data_file;
  std::string units = "lj";
  std::vector<std::string> masses;  // "TYPE=MASS"
  double timestep = 0;
  std::string potential;  // TOML table (cg::potential), or empty: none recorded
  std::filesystem::path output;
};

// Import options from a configuration (cg-md import -c FILE / --set): keys units, timestep,
// masses (per-type array, type 1 first), data (LAMMPS data file), potential (a table of
// cg::potential keys), potential_file (a TOML file with such a table, or a LAMMPS input whose
// pair commands are taken), pair (LAMMPS pair command lines). Unknown keys are refused.
void apply_import_config(const Config& cfg, ImportOptions& opt);
// The potential TOML of a file: a cg::potential table (TOML with `style` or [potential]) or a
// LAMMPS input's pair_style / pair_coeff / pair_modify lines.
std::string potential_of_file(const std::string& path);

// Returns the number of frames written.
std::size_t import_trajectory(const ImportOptions& opt, io::Provenance prov);

}  // namespace cg::md
