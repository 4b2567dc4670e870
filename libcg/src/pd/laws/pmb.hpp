#pragma once
// PMB (LAMMPS peri/pmb): f = c s beta, micropotential w = 1/2 c s^2 r0 (halved per end);
// c [E/L^(2d+1)] per unit stretch (force/length^6 in 3D).
#include "bond_state.hpp"

namespace cg::pd::kernels {

struct PmbBond {
  double c;
  CG_PD_LAW BondPair force(BondState b) const {
    const double f = c * b.s * b.beta;
    return {f, f};
  }
  CG_PD_LAW BondPair energy(BondState b) const {
    const double w = 0.5 * (0.5 * c * b.s * b.s * b.r0) * b.beta;
    return {w, w};
  }
};

}  // namespace cg::pd::kernels
