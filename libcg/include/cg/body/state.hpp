#pragma once
// The many-body (state) term of a linear-bond body: what node-pair bonds cannot carry
// (docs/theory.md §3.4). 3D bodies.
//
// Bonds with the force constants of a many-body potential (EAM) or of a fit to the MD (tdep)
// reproduce every phonon of the crystal, but the energy of a homogeneous deformation
// H_ij = du_i/dx_j of node-pair bonds, 1/2 H:A:H with the bonds' tensor
//   A_ijkl = 1/(2V) sum_I V_I sum_J V_J C_ik zeta_j zeta_l                           [E/L^d]
// is symmetric under j <-> l: a Cauchy-like relation (C12 = A_xxyy = A_xyyx) that the crystal's
//   AA_ijkl = C_ijkl + delta_ik sigma_jl                                              [E/L^d]
// (C with the Voigt symmetries, sigma its reference stress) breaks: EAM copper by
// C12 - C44 = 48 GPa. The phonons see only the part of AA symmetric in j, l (the acoustic tensor
// rho v^2 = AA_ijkl n_j n_l); the bonds reproduce that part, so A = sym_jl(AA), and what is
// missing, N = AA - A, is antisymmetric in j <-> l: a null Lagrangian.
//
// The state term gives node I the energy density
//   W_s(I) = sigma_s : G_I + 1/2 G_I : N : G_I                                        [E/L^d]
// of its nonlocal displacement gradient over its bonds (eta_IJ = u_J - u_I)
//   G_I = sum_J V_J eta_IJ (x) M_I^-1 zeta_IJ,   M_I = sum_J V_J zeta_IJ (x) zeta_IJ   [L^(d+2)]
// G_I = H exactly for every homogeneous deformation, so the body's homogeneous energy becomes
// sigma:H + 1/2 H:AA:H (sigma = bond stress + sigma_s). For a node whose bonds come in +-zeta
// pairs of equal volumes (any node of a periodic crystal or grid body) N's antisymmetry makes the
// term's dynamical matrix vanish at every wave vector: the phonons are unchanged. It acts on box
// deformations (stress, elastic constants, barostats) and at free surfaces (tractions).
// Forces (the correspondence form): with P_I = sigma_s + N:G_I, the pair force per V_I V_J on I
//   g_IJ = (P_I M_I^-1 + P_J M_J^-1) zeta_IJ.
#include <Eigen/Dense>

#include "cg/body/body.hpp"

namespace cg::body {

// The node-pair bonds' part of elastic_tensor: A (ij, kl) above [E/L^d].
Eigen::Matrix<double, 9, 9> bond_elastic_tensor(const Body& b);
// The bonds' reference stress (1/V) dU_bonds/dH at H = 0 = 1/(2V) sum V_I V_J f0 (x) zeta [E/L^d].
Eigen::Matrix3d bond_reference_stress(const Body& b);

// The crystal's tensors from the bonds' A and the total reference stress sigma: C (Voigt
// 6x6, xx yy zz yz xz xy) by least squares on sym_jl(C)_ijkl = A_ijkl - delta_ik sigma_jl
// (81 equations, 21 unknowns: exact for a cubic crystal; the relative residual measures the
// bonds' departure from a rotation-invariant crystal otherwise), AA = C + delta sigma, N = AA - A.
struct StateFit {
  Eigen::Matrix<double, 6, 6> voigt = Eigen::Matrix<double, 6, 6>::Zero();    // C [E/L^d]
  Eigen::Matrix<double, 9, 9> modulus = Eigen::Matrix<double, 9, 9>::Zero();  // N [E/L^d]
  double residual = 0;                                                        // relative
};
StateFit fit_state(const Eigen::Matrix<double, 9, 9>& A, const Eigen::Matrix3d& sigma);

// Gives a 3D linear-bond body its state term for a total reference stress `reference_stress`
// [E/L^d]: sigma_s = reference_stress - bond_reference_stress(b), N from fit_state. Appends a
// history line. Throws cg::Error for a body that is not 3D or has no bonds.
StateFit add_state_term(Body& b, const Eigen::Matrix3d& reference_stress);

// Index of the 9x9 (ij, kl) tensors: row/column 3 i + j.
inline int pair_index(int i, int j) { return 3 * i + j; }

}  // namespace cg::body
