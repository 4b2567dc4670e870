#pragma once
// Readers for LAMMPS text files.
// DumpReader: `dump custom` text files (optionally gzip-compressed), any column order; needs
// id and type, and one of x y z | xu yu zu | xs ys zs | xsu ysu zsu; optional vx vy vz, fx fy fz (forces) and
// ix iy iz. Orthogonal and triclinic boxes ("ITEM: BOX BOUNDS xy xz yz ..."). Frames come out
// sorted by id with positions wrapped into the box and image flags set.
// read_data_masses: the Masses section (and atom type count) of a LAMMPS data file.
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::io {

struct DumpFrame {
  Frame frame;
  std::vector<std::int64_t> id;       // sorted
  std::vector<std::int32_t> species;  // by sorted id
};

class DumpReader {
 public:
  explicit DumpReader(const std::filesystem::path& path);
  ~DumpReader();
  // Next frame, or nullopt at the end of the file. Throws cg::Error naming file:line.
  std::optional<DumpFrame> next();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct DataFileInfo {
  int ntypes = 0;
  std::map<int, double> masses;  // type -> mass
};
DataFileInfo read_data_masses(const std::filesystem::path& path);

}  // namespace cg::io
