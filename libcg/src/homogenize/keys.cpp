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
           "node spacing h: one value or one per dimension; must divide periodic box lengths (within 1e-4, then L/n "
           "exactly)"},
          {"method",
           K::choice,
           "\"auto\"",
           "",
           "",
           Range::any(),
           {"auto", "fft", "direct"},
           "fft (periodic boxes, FFTW), direct (sums, any box); auto: fft for periodic pair bodies with few bond "
           "classes"},
          {"quadrature", K::integer, "5", "", "", Range::between(1, 40), {}, "Gauss-Hermite points for thermal bonds"},
          {"weighting.kind", K::choice, "\"cosine\"", "", "", Range::any(), Weighting::kinds(),
           "weighting function phi (table: weighting.s, weighting.phi)"},
          {"weighting.region",
           K::real_or_reals,
           "",
           "twice the spacing, at most a periodic box",
           "L",
           Range::positive(),
           {},
           "full widths of the box-shaped averaging region: one value or one per dimension (two spacings share every "
           "atom among the 2^d nodes around it)"},
          {"weighting.s",
           K::reals,
           "",
           "required by kind = table",
           "",
           Range::any(),
           {},
           "table: abscissae s in [0, 1] of the profile g (mirrored; must integrate to 1 over [-1, 1] within 1e-6)"},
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
