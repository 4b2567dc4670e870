#include "cg/homogenize/keys.hpp"

#include "cg/homogenize/weighting.hpp"

namespace cg::homogenize {

// long-function: a declaration table, one entry per key (data, not logic).
const KeyTable& config_keys() {
  using K = KeyType;
  static const KeyTable t(
      "cg-homogenize",
      {
          {"spacing",
           K::real_or_reals,
           "",
           "the box in whole cells of about 4 atoms per node in 3D, 2 in 1D/2D",
           "L",
           Range::positive(),
           {},
           "node spacing h: one value or one per dimension"},
          {"method",
           K::choice,
           "\"auto\"",
           "",
           "",
           Range::any(),
           {"auto", "fft", "direct"},
           "auto: fft for periodic pair bodies with few bond classes, else direct sums"},
          {"quadrature", K::integer, "5", "", "", Range::between(1, 40), {}, "quadrature points of the bond split"},
          {"weighting.kind", K::choice, "\"cosine\"", "", "", Range::any(), Weighting::kinds(),
           "weighting function phi (table: weighting.s, weighting.phi)"},
          {"weighting.region",
           K::real_or_reals,
           "",
           "twice the spacing, at most a periodic box",
           "L",
           Range::positive(),
           {},
           "full widths of the averaging box: one value or one per dimension"},
          {"weighting.s",
           K::reals,
           "",
           "required by kind = table",
           "",
           Range::any(),
           {},
           "abscissae s in [0, 1] of a tabulated phi"},
          {"weighting.phi",
           K::reals,
           "",
           "required by kind = table",
           "",
           Range::any(),
           {},
           "values of a tabulated phi at weighting.s"},
      });
  return t;
}

}  // namespace cg::homogenize
