#pragma once
// The in-memory trajectory data model shared by every stage (the Box is cg/core/geometry.hpp).
// Positions are stored wrapped into the box together with
// integer image flags; unwrapped = x + ix a + iy b + iz c.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/core/geometry.hpp"
#include "cg/core/units.hpp"

namespace cg {

// Per-frame thermodynamic observables (NaN where not recorded).
struct Thermo {
  double temperature = 0;
  double potential_energy = 0;  // total, energy units
  double kinetic_energy = 0;    // total, energy units
  double pressure = 0;
  std::array<double, 6> pressure_tensor{};  // xx yy zz xy xz yz, pressure units
};

struct Frame {
  std::int64_t step = 0;
  double time = 0;
  Box box;
  std::vector<double> x;            // 3N, in id order
  std::vector<double> v;            // 3N or empty
  std::vector<double> f;            // 3N per-atom forces [E/L] or empty (H5MD /particles/<g>/force)
  std::vector<std::int32_t> image;  // 3N or empty
  bool has_thermo = false;
  Thermo thermo;

  // Unwrapped position of atom i.
  Eigen::Vector3d unwrapped(std::size_t i) const;
};

// What does not change between frames.
struct TrajectoryMeta {
  std::string units = "lj";
  std::vector<std::int64_t> id;       // sorted ascending
  std::vector<std::int32_t> species;  // LAMMPS atom types, 1-based
  std::vector<double> mass;           // per atom
  double timestep = 0;                // time units
  int dimension = 3;
  std::string lammps_version;  // empty when not produced by LAMMPS here
  std::string spec;            // the run's spec (TOML) or import description
  std::string potential;       // the potential as a TOML table (used by later stages)
  std::size_t natoms() const { return id.size(); }
};

// The checks every trajectory reader applies where the data enters (throw cg::Error naming
// `where`, the frame, step and atom id, and the value):
// check_meta: ids ascending and unique, types >= 1, masses positive and finite (when given),
// timestep finite and >= 0, dimension 1..3.
void check_meta(const TrajectoryMeta& m, const std::string& where);
// check_frame: the box (Box::check), time finite, positions and velocities finite, image flags
// within +-2^30; `index` is the frame's position in its file.
void check_frame(const Frame& f, const TrajectoryMeta& m, std::size_t index, const std::string& where);

}  // namespace cg
