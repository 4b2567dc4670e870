#include "cg/core/geometry.hpp"

#include <cmath>

#include "cg/core/error.hpp"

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

void Box::check(const std::string& where) const {
  for (int d = 0; d < 3; ++d) {
    const auto u = static_cast<std::size_t>(d);
    const std::string ax(1, "xyz"[d]);
    if (!std::isfinite(lo[u]))
      throw Error(where + ": box origin " + ax + "lo is not finite (" + format_value(lo[u]) + ")");
    if (!(len[u] > 0) || !std::isfinite(len[u]))
      throw Error(where + ": box length l" + ax + " must be positive and finite (got " + format_value(len[u]) + ")");
  }
  const double tilt[3] = {xy, xz, yz};
  const char* name[3] = {"xy", "xz", "yz"};
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(tilt[k]))
      throw Error(where + ": box tilt " + name[k] + " is not finite (" + format_value(tilt[k]) + ")");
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
