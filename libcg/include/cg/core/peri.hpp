#pragma once
// The conventions of LAMMPS' PERI package that the PD engine, its LAMMPS export and the PD
// dispersion closed forms share (LAMMPS pair peri/pmb, peri/lps: pair_peri_*.cpp), written once.
//
// Short-range contact: two nodes closer than d_c = min(kContactFraction r0, kContactReach lc)
// repel (r0 their reference distance, lc the lattice spacing); pairs beyond kContactReach lc
// never touch.
//
// Partial volumes: a bond of reference length r0 near the horizon delta counts with the fraction
//   beta(r0) = pa r0 + pb,  pa = -1 / (2 h),  pb = 1 + (delta - h) / (2 h),  h = lc / 2,
// of its partner's volume when |r0 - delta| <= h, else 1 (beta = 1/2 at r0 = delta). The
// expression is LAMMPS' own, term for term, so results agree with it to round-off.
#include <cmath>

namespace cg::peri {

inline constexpr double kContactFraction = 0.9;  // of r0
inline constexpr double kContactReach = 1.35;    // of lc

struct PartialVolumeCoefficients {
  double pa, pb;
};
inline PartialVolumeCoefficients partial_volume_coefficients(double delta, double half_lc) {
  return {-1.0 / (2 * half_lc), 1.0 + ((delta - half_lc) / (2 * half_lc))};
}
inline double partial_volume_scale(double r0, double delta, double half_lc) {
  if (std::abs(r0 - delta) <= half_lc) {
    const auto [pa, pb] = partial_volume_coefficients(delta, half_lc);
    return pa * r0 + pb;
  }
  return 1.0;
}

}  // namespace cg::peri
