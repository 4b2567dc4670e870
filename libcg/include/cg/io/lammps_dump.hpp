#pragma once
// Readers for LAMMPS text files.
// DumpReader: `dump custom` text files (optionally gzip-compressed), any column order; needs
// id and type, and one of x y z | xu yu zu | xs ys zs | xsu ysu zsu; optional vx vy vz, fx fy fz (forces) and
// ix iy iz. Orthogonal and triclinic boxes ("ITEM: BOX BOUNDS xy xz yz ..."). Frames come out
// sorted by id with positions wrapped into the box and image flags set.
// Every value is checked where it is read: non-finite numbers, atom ids < 1, types outside
// 1..2^31-1, image flags beyond +-2^30, non-positive box lengths and atoms counts that the
// frame does not hold are refused naming file:line, the step and the atom id. The claimed atom
// count is never used to allocate (a header claiming 1e11 atoms fails at the end of the file).
// read_data_masses: the Masses section (and atom type count) of a LAMMPS data file; masses
// must be positive and finite, types in 1..(atom types), each given once.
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

  struct Impl;  // opaque (the parser's state)

 private:
  std::unique_ptr<Impl> impl_;
};

struct DataFileInfo {
  int ntypes = 0;
  std::map<int, double> masses;  // type -> mass
};
DataFileInfo read_data_masses(const std::filesystem::path& path);

}  // namespace cg::io
