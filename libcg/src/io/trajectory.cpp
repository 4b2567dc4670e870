#include "cg/io/trajectory.hpp"

#include <cmath>

namespace cg {

Eigen::Vector3d Frame::unwrapped(std::size_t i) const {
  Eigen::Vector3d p(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
  if (image.empty()) return p;
  const Eigen::Vector3d n(image[3 * i], image[3 * i + 1], image[3 * i + 2]);
  return p + box.h() * n;
}

}  // namespace cg
