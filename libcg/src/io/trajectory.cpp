#include "cg/io/trajectory.hpp"

#include <cmath>
#include <cstdlib>

#include "cg/core/error.hpp"

namespace cg {

Eigen::Vector3d Frame::unwrapped(std::size_t i) const {
  Eigen::Vector3d p(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
  if (image.empty()) return p;
  const Eigen::Vector3d n(image[3 * i], image[3 * i + 1], image[3 * i + 2]);
  return p + box.h() * n;
}

void check_meta(const TrajectoryMeta& m, const std::string& where) {
  const std::size_t n = m.natoms();
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0 && m.id[k] <= m.id[k - 1])
      throw Error(where + ": atom ids are not ascending and unique (id " + std::to_string(m.id[k]) + " follows " +
                  std::to_string(m.id[k - 1]) + ")");
    if (k < m.species.size() && m.species[k] < 1)
      throw Error(where + ": atom id " + std::to_string(m.id[k]) + ": type " + std::to_string(m.species[k]) +
                  " is not a LAMMPS type (>= 1)");
    if (k < m.mass.size() && (!(m.mass[k] > 0) || !std::isfinite(m.mass[k])))
      throw Error(where + ": atom id " + std::to_string(m.id[k]) + ": mass must be positive and finite (got " +
                  format_value(m.mass[k]) + ")");
  }
  if (!(m.timestep >= 0) || !std::isfinite(m.timestep))
    throw Error(where + ": timestep must be finite and >= 0 (got " + format_value(m.timestep) + ")");
  if (m.dimension < 1 || m.dimension > 3)
    throw Error(where + ": dimension must be 1, 2 or 3 (got " + std::to_string(m.dimension) + ")");
}

void check_frame(const Frame& f, const TrajectoryMeta& m, std::size_t index, const std::string& where) {
  const std::string at = where + ": frame " + std::to_string(index) + " (step " + std::to_string(f.step) + ")";
  f.box.check(at);
  if (!std::isfinite(f.time)) throw Error(at + ": time is not finite (" + format_value(f.time) + ")");
  auto atom = [&](std::size_t k) {
    return at + ": atom id " + std::to_string(k / 3 < m.id.size() ? m.id[k / 3] : 0) + ": ";
  };
  const std::string axis = "xyz";
  for (std::size_t k = 0; k < f.x.size(); ++k)
    if (!std::isfinite(f.x[k]))
      throw Error(atom(k) + "position " + axis[k % 3] + " is not finite (" + format_value(f.x[k]) + ")");
  for (std::size_t k = 0; k < f.v.size(); ++k)
    if (!std::isfinite(f.v[k]))
      throw Error(atom(k) + "velocity v" + axis[k % 3] + " is not finite (" + format_value(f.v[k]) + ")");
  constexpr std::int32_t kMaxImage = 1 << 30;
  for (std::size_t k = 0; k < f.image.size(); ++k)
    if (f.image[k] > kMaxImage || f.image[k] < -kMaxImage)
      throw Error(atom(k) + "image flag i" + axis[k % 3] + " = " + std::to_string(f.image[k]) + " is beyond +-2^30");
}

}  // namespace cg
