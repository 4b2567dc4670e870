#pragma once
// Geometry shared by every stage: the simulation box in LAMMPS' convention.
// Origin lo [L]; edge vectors a = (lx,0,0), b = (xy,ly,0), c = (xz,yz,lz) [L]; the box matrix
// h has them as columns, so a point with fractional coordinates s is x = lo + h s.
#include <array>
#include <string>

#include <Eigen/Dense>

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
  // Throws cg::Error "where: box ...: what (value)" unless lo and the tilts are finite and every
  // length is positive and finite (the check every reader applies to a box it reads).
  void check(const std::string& where) const;
};

}  // namespace cg
