#pragma once
// Weighting functions phi(q) of homogenization (docs/theory.md §4.1) over a box-shaped averaging
// region A = [-R_0, R_0] x ... (R_d half-widths [L], d < dimension), separable:
//   phi(q) = prod_{d < dim} g(q_d / R_d) / R_d        [1/L^dim],  int_A phi dV = 1, phi(-q) = phi(q)
// with a 1D profile g on [-1, 1], int g = 1, g >= 0, even:
//   tophat        g = 1/2
//   cosine        g = (1 + cos(pi s)) / 2
//   cubic_spline  g = 2 M4(2|s|), M4(t) = 2/3 - t^2 + t^3/2 (t < 1), (2 - t)^3/6 (1 <= t < 2)
//   gaussian      g = exp(-s^2 / (2 w^2)) / Z, w = 1/3, truncated at |s| = 1, Z = w sqrt(2 pi) erf(1/(w sqrt 2))
//   table         piecewise linear through user points (s_i, g_i), s in [0, 1] (mirrored);
//                 refused unless it integrates to 1 within 1e-6 and is non-negative.
#include <array>
#include <string>
#include <vector>

#include "cg/core/registry.hpp"

namespace cg::homogenize {

class Weighting {
 public:
  // kind: tophat | cosine | cubic_spline | gaussian | table; table_s, table_g for "table".
  Weighting(const std::string& kind, std::array<double, 3> half_width, int dimension, std::vector<double> table_s = {},
            std::vector<double> table_g = {});
  double profile(double s) const;                      // g(s), 0 outside [-1, 1]
  double value(const std::array<double, 3>& q) const;  // phi(q) [1/L^dim]
  const std::string& kind() const { return kind_; }
  const std::array<double, 3>& half_width() const { return R_; }
  int dimension() const { return dim_; }
  // The profiles by name (cg/core/registry.hpp): g(a) for a = |s| in [0, 1]; "table" has none
  // (its g comes from the table). Adding one is adding an entry in weighting.cpp.
  using Profile = double (*)(double);
  static const Registry<Profile>& registry();
  static const std::vector<std::string>& kinds();
  std::string describe() const;

 private:
  std::string kind_;
  Profile g_ = nullptr;  // null: the table
  std::array<double, 3> R_;
  int dim_;
  std::vector<double> ts_, tg_;
};

}  // namespace cg::homogenize
