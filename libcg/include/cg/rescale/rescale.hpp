#pragma once
// Rescaling the horizon of a PD body (docs/theory.md §5): delta -> delta', eps = delta/delta',
//   W'(x, Y') = W(x, E_eps Y'),  (E_eps Y')<xi> = eps Y'<xi / eps>.
// On the family of a node: a bond xi with micropotential Phi becomes a bond xi' = xi/eps with
// Phi'(y') = Phi(eps y') and the same weight c [1/L^d]; rho is unchanged. Hence for homogeneous
// Y' = F: W'(F) = W(F) (moduli and long-wave sound speeds are invariant) and, bond-based,
//   C'(xi') = eps^(d+2) C(eps xi')   [E/L^(2d+2)],   1D: omega'^2(kappa) = eps^2 omega^2(kappa/eps).
// The node-pair bonds are re-split from the new family onto the body's node grid, so only grid
// bodies (from cg-homogenize) can be rescaled; delta' below the node spacing is refused.
//
// Standard PD parameters that best represent the body at delta' (same long-wave elastic moduli;
// docs/theory.md §5.2): from the elastic tensor of the bonds c_ijkl [E/L^d], symmetrized,
//   3D  K = Voigt bulk, G = Voigt shear;  PMB c = 18 K / (pi delta'^4)  [E/L^6 per unit stretch];
//       LPS K, G;  critical stretch s0 = sqrt(5 G0 / (9 K delta'))  (G0 [E/L^2])
//   1D  EA = c_1111 [E/L] (axial stiffness, a force);  E = EA / A;  PMB c = 2 E / (A delta'^2);
//       s0 = sqrt(3 G0 / (E delta'))
#include <string>

#include "cg/body/body.hpp"

namespace cg::rescale {

struct RescaleOptions {
  double horizon = 0;  // delta' [L], required
  int quadrature = 5;
};

body::Body rescale_body(const body::Body& in, const RescaleOptions& opt);

struct PdParameters {
  int dimension = 3;
  double horizon = 0;                // delta' [L]
  double density = 0;                // mean mass density [M/L^d]
  double C11 = 0, C12 = 0, C44 = 0;  // cubic-symmetrized Voigt constants [E/L^d] (3D)
  double K = 0, G = 0;               // 3D Voigt bulk and shear moduli [E/L^3]
  double E = 0;                      // 1D Young's modulus E = EA/A [E/L^3]
  double EA = 0;                     // 1D axial stiffness [E/L]
  double pmb_c = 0;                  // PMB micromodulus c [E/L^7]: bond force per volume^2 per unit stretch
  double G0 = 0, s0 = 0;             // fracture energy [E/L^2] and critical stretch (0 when G0 not given)
  double sound_longitudinal = 0;     // long-wave speeds along x [L/T in the run's mvv2e]
  std::string text() const;          // "key = value" lines (TOML)
};

// area: the 1D cross-section A [L^2] (ignored in 3D). Sound speeds use the body units' mvv2e.
PdParameters pd_parameters(const body::Body& b, double G0 = 0, double area = 1);

// Continuum 1D dispersion of node I from its family: rho omega^2 = sum_b c_b K_b (1 - cos kappa xi_b)
// (K_b = d^2 Phi_b/dy_x^2 at xi_b) [omega^2 in (E/M)/L^2 units].
double family_omega2_1d(const body::Body& b, std::size_t I, double kappa, int quadrature = 5);

}  // namespace cg::rescale
