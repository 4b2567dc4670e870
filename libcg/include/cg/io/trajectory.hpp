#pragma once
// The in-memory trajectory data model shared by every stage.
// Box: LAMMPS convention. Origin lo; edge vectors a = (lx,0,0), b = (xy,ly,0), c = (xz,yz,lz)
// (lengths in the run's length unit). Positions are stored wrapped into the box together with
// integer image flags; unwrapped = x + ix a + iy b + iz c.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/core/units.hpp"

namespace cg {

struct Box {
  std::array<double, 3> lo{0, 0, 0};
  std::array<double, 3> len{1, 1, 1};  // lx, ly, lz
  double xy = 0, xz = 0, yz = 0;
  std::array<bool, 3> periodic{true, true, true};

  bool triclinic() const { return xy != 0 || xz != 0 || yz != 0; }
  // Columns are the edge vectors a, b, c.
  Eigen::Matrix3d h() const;
  double volume() const { return len[0] * len[1] * len[2]; }
  // Fractional coordinates of a point (0..1 inside the box).
  Eigen::Vector3d to_fractional(const Eigen::Vector3d& x) const;
  Eigen::Vector3d from_fractional(const Eigen::Vector3d& s) const;
  // Minimum-image displacement along periodic directions.
  Eigen::Vector3d minimum_image(Eigen::Vector3d d) const;
  static Box from_h(const Eigen::Matrix3d& h, const std::array<double, 3>& lo = {0, 0, 0});
};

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
  std::string lammps_version;         // empty when not produced by LAMMPS here
  std::string spec;                   // the run's spec (TOML) or import description
  std::string potential;              // the potential as a TOML table (used by later stages)
  std::size_t natoms() const { return id.size(); }
};

}  // namespace cg
