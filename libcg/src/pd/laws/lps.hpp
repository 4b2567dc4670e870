#pragma once
// LPS (LAMMPS peri/lps), the bond part after the dilatation pass:
//   c_i = c_j = beta ((3K - 5G) w (theta_i/m_i + theta_j/m_j) r0 + 15 G w (1/m_i + 1/m_j) e),
//   influence w = 1/|xi| (Inverse) or 1, e = r - r0; deviatoric energy 1/2 15G/m w (e - theta r0/3)^2.
// Inverse is a template parameter so that the loops vectorize.
#include <cstddef>

#include "bond_state.hpp"

namespace cg::pd::kernels {

struct LpsData {
  double K = 0, G = 0;
  bool inverse = true;
  const double* m = nullptr;  // weighted volume per node
  double* theta = nullptr;    // dilatation per node (written)
};

template <bool Inverse>
struct LpsBond {
  double a1, g15;    // 3K - 5G, 15 G
  const double* tm;  // theta / m per node
  const double* im;  // 1 / m per node (0 without bonds)
  const double* theta;
  CG_PD_LAW BondPair force(BondState b) const {
    const double om = Inverse ? b.ir0 : 1.0;
    const double c = b.beta * (a1 * om * (tm[b.i] + tm[b.j]) * b.r0 + g15 * om * (im[b.i] + im[b.j]) * b.dr);
    return {c, c};
  }
  CG_PD_LAW BondPair energy(BondState b) const {
    const double om = Inverse ? 1.0 / b.r0 : 1.0;
    const double edi = b.dr - (theta[b.i] * b.r0 / 3.0), edj = b.dr - (theta[b.j] * b.r0 / 3.0);
    return {0.5 * g15 * im[b.i] * om * (edi * edi) * b.beta, 0.5 * g15 * im[b.j] * om * (edj * edj) * b.beta};
  }
};

}  // namespace cg::pd::kernels
