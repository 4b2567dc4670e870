#include "cg/core/geometry.hpp"

#include <cmath>

namespace cg {

Eigen::Matrix3d Box::h() const {
  Eigen::Matrix3d m;
  m << len[0], xy, xz,  //
      0, len[1], yz,    //
      0, 0, len[2];
  return m;
}

Box Box::from_h(const Eigen::Matrix3d& m, const std::array<double, 3>& lo) {
  Box b;
  b.lo = lo;
  b.len = {m(0, 0), m(1, 1), m(2, 2)};
  b.xy = m(0, 1);
  b.xz = m(0, 2);
  b.yz = m(1, 2);
  return b;
}

Eigen::Vector3d Box::to_fractional(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d d = x - Eigen::Vector3d(lo[0], lo[1], lo[2]);
  // Upper-triangular solve.
  Eigen::Vector3d s;
  s[2] = d[2] / len[2];
  s[1] = (d[1] - yz * s[2]) / len[1];
  s[0] = (d[0] - xy * s[1] - xz * s[2]) / len[0];
  return s;
}

Eigen::Vector3d Box::from_fractional(const Eigen::Vector3d& s) const {
  return Eigen::Vector3d(lo[0], lo[1], lo[2]) + h() * s;
}

Eigen::Vector3d Box::minimum_image(Eigen::Vector3d d) const {
  // Reduce z, then y, then x (valid for LAMMPS-style tilt limits).
  if (periodic[2]) {
    const double n = std::round(d[2] / len[2]);
    d[2] -= n * len[2];
    d[1] -= n * yz;
    d[0] -= n * xz;
  }
  if (periodic[1]) {
    const double n = std::round(d[1] / len[1]);
    d[1] -= n * len[1];
    d[0] -= n * xy;
  }
  if (periodic[0]) d[0] -= std::round(d[0] / len[0]) * len[0];
  return d;
}

}  // namespace cg
