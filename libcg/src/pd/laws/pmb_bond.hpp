#pragma once
// PMB with a micromodulus per bond and direction (model pmb_bond): c[2k] acts on node i,
// c[2k + 1] on node j.
#include "bond_state.hpp"

namespace cg::pd::kernels {

struct PerBondPmb {
  const double* c;
  CG_PD_LAW BondPair force(BondState b) const { return {c[2 * b.k] * b.s * b.beta, c[2 * b.k + 1] * b.s * b.beta}; }
  CG_PD_LAW BondPair energy(BondState b) const {
    const double w = 0.5 * 0.5 * b.s * b.s * b.r0 * b.beta;
    return {c[2 * b.k] * w, c[2 * b.k + 1] * w};
  }
};

}  // namespace cg::pd::kernels
