#pragma once
// Closed-form dispersion of linear bond-based peridynamics, rho omega^2 a = M(kappa) a with
//   M(kappa) = int_H (1 - cos kappa . xi) C(xi) dV_xi          [E/L^(d+2)]
// (all frequencies are returned as omega [1/T]: omega^2 = ftm2v M / rho).
// 1D, micromodulus C(|xi|) on |xi| <= delta, E = m_2 = int_0^delta C xi^2 dxi (so that the long
// waves travel at sqrt(E/rho)):
//   constant C0 (E = C0 delta^3/3):  omega^2 = (6E/(rho delta^2)) (1 - sin(kappa delta)/(kappa delta))
//   PMB C = c/|xi| (E = c delta^2/2): omega^2 = (4E/(rho delta^2)) Cin(kappa delta),
//                                      Cin(x) = gamma + ln x - Ci(x) = int_0^x (1 - cos t)/t dt
//   Gaussian C = (4E/(l^3 sqrt(pi))) exp(-xi^2/l^2) (unbounded horizon):
//                                      omega^2 = (4E/(rho l^2)) (1 - exp(-kappa^2 l^2/4))
// 3D PMB (C = c xi^ xi^T / |xi|, x = kappa delta), isotropic:
//   rho omega_L^2 = (2 pi c/(3 delta kappa^3)) [x^3 + 6x(1 + cos x) - 12 sin x]
//   rho omega_T^2 = (2 pi c/(3 delta kappa^3)) [x^3 - 6x + 6 sin x]  (twice); long waves 9K/5, 3K/5
//   with c = 18 K/(pi delta^4). Small x uses the Taylor series (no cancellation).
//
// A PD lattice as cg-pd and LAMMPS PERI build it: nodes on a simple cubic lattice of spacing lc,
// volume V (default lc^d), density rho, a bond to every node within delta, partial-volume factor
// beta = 1 for |xi| <= delta - lc/2 falling linearly to 1/2 at delta. For the models `pmb`
// (small amplitudes) and `linear` the force density is sum_j c beta V (xi^ . eta)/|xi| xi^, i.e.
// C = c beta xi^ xi^T/|xi| per bond: Phi_ij = -V^2 C, node mass m = rho V.
#include <string>
#include <vector>

#include "cg/dispersion/dynamics.hpp"

namespace cg::dispersion {

struct ClosedForm {
  std::string micromodulus = "constant";  // constant | pmb | gaussian (1D) ; pmb (3D)
  int dimension = 1;
  double modulus = 0;  // 1D: E = m_2 = int_0^delta C xi^2 dxi [E/L]: long waves rho omega^2 = E kappa^2
  double c = 0;        // 3D PMB micromodulus [E/L^7] (force density per unit volume per unit stretch)
  double density = 0;  // rho [M/L^d]
  double horizon = 0;  // delta [L] (constant, pmb)
  double length = 0;   // l [L] (gaussian)
  std::string units = "lj";
  std::string where = "source";
};

// Checks the parameters (UsageError naming where.key).
void validate(const ClosedForm& cf);
// omega^2 [1/T^2] at wave number kappa [1/L] (1D: one value; 3D PMB: {T, T, L}).
std::vector<double> closed_form_omega2(const ClosedForm& cf, double kappa);
Curve closed_form_curve(const ClosedForm& cf, const std::vector<KPoint>& points);

// Cin(x) = int_0^x (1 - cos t)/t dt, accurate to ~1e-15 relative for all x >= 0.
double cin(double x);

struct PdLattice {
  std::string model = "linear";  // linear | pmb
  int dimension = 3;
  double c = 0;        // [E/L^(2d+1)]: force density per unit volume per unit stretch (cg-pd's model.c)
  double horizon = 0;  // delta [L]
  double spacing = 0;  // lc [L]
  double density = 0;  // rho [M/L^d]
  double volume = 0;   // V [L^d] (0: lc^d)
  std::string units = "lj";
  std::string where = "source";
};
ForceConstants pd_lattice_force_constants(const PdLattice& pl);

}  // namespace cg::dispersion
