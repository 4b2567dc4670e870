#include "cg/potential/evaluate.hpp"

#include <cmath>

#include "cg/core/error.hpp"

namespace cg::potential {

Evaluation evaluate(const Potential& pot, const NeighbourList& nl, const std::vector<std::int32_t>& species) {
  const std::size_t N = nl.natoms();
  if (species.size() != N) throw Error("evaluate: species array does not match the atom count");
  Evaluation ev;
  ev.energy_atom.assign(N, 0.0);
  ev.force.assign(3 * N, 0.0);
  ev.dedr.assign(nl.size(), 0.0);
  const bool emb = pot.embedded();
  if (emb) {
    ev.rho.assign(N, 0.0);
    ev.fp.assign(N, 0.0);
    for (std::size_t i = 0; i < N; ++i)
      for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
        const std::size_t j = static_cast<std::size_t>(nl.j[e]);
        const double r = std::sqrt(nl.d[3 * e] * nl.d[3 * e] + nl.d[3 * e + 1] * nl.d[3 * e + 1] +
                                   nl.d[3 * e + 2] * nl.d[3 * e + 2]);
        ev.rho[i] += pot.density(species[i], species[j], r).v;
        ev.rho[j] += pot.density(species[j], species[i], r).v;
      }
    for (std::size_t i = 0; i < N; ++i) {
      const Radial F = pot.embedding(species[i], ev.rho[i]);
      ev.fp[i] = F.d1;
      ev.energy_atom[i] += F.v;
      ev.energy += F.v;
    }
  }
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      const std::size_t j = static_cast<std::size_t>(nl.j[e]);
      const Eigen::Vector3d d(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]);
      const double r = d.norm();
      if (!(r > 0)) throw Error("evaluate: atoms " + std::to_string(i) + " and " + std::to_string(j) + " coincide");
      const Radial ph = pot.pair(species[i], species[j], r);
      double g = ph.d1;
      if (emb)
        g +=
            ev.fp[i] * pot.density(species[i], species[j], r).d1 + ev.fp[j] * pot.density(species[j], species[i], r).d1;
      ev.dedr[e] = g;
      ev.energy += ph.v;
      ev.energy_atom[i] += 0.5 * ph.v;
      ev.energy_atom[j] += 0.5 * ph.v;
      const Eigen::Vector3d f = (g / r) * d;  // force on i
      for (int k = 0; k < 3; ++k) {
        ev.force[3 * i + k] += f[k];
        ev.force[3 * j + k] -= f[k];
      }
      ev.virial -= (g / r) * d * d.transpose();
    }
  return ev;
}

}  // namespace cg::potential
