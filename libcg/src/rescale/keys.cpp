#include "cg/rescale/keys.hpp"

namespace cg::rescale {

// long-function: a declaration table, one entry per key (data, not logic).
const KeyTable& config_keys() {
  using K = KeyType;
  static const KeyTable t(
      "cg-rescale",
      {
          {"horizon",
           K::real,
           "",
           "twice the body's horizon",
           "L",
           Range::positive(),
           {},
           "the new horizon delta' (at least the node spacing)"},
          {"fracture_energy",
           K::real,
           "0.0",
           "0: no critical stretch",
           "E/L^2",
           Range::nonnegative(),
           {},
           "fracture energy G0 for the critical stretch s0"},
          {"area", K::real, "1.0", "", "L^2", Range::positive(), {}, "cross-section A of a 1D body (E = EA / A)"},
          {"quadrature", K::integer, "5", "", "", Range::between(1, 40), {}, "Gauss-Hermite points of thermal bonds"},
      });
  return t;
}

}  // namespace cg::rescale
