#pragma once
// cg-md import: LAMMPS text dumps (dump custom, any column order, .gz) or LAMMPS' own
// `dump h5md` files, plus masses from a LAMMPS data file (or --mass TYPE=M), into the same
// H5MD 1.1 layout that cg-md writes. Frames stream: memory does not grow with frames.
#include <filesystem>
#include <string>
#include <vector>

#include "cg/io/provenance.hpp"

namespace cg::md {

struct ImportOptions {
  std::vector<std::string> dumps;
  std::string data_file;
  std::string units = "lj";
  std::vector<std::string> masses;  // "TYPE=MASS"
  double timestep = 0;
  std::filesystem::path output;
};

// Returns the number of frames written.
std::size_t import_trajectory(const ImportOptions& opt, io::Provenance prov);

}  // namespace cg::md
