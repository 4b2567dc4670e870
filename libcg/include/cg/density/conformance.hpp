#pragma once
// Conformance (docs/theory.md §2.4): maps ŷ with p_k(ŷ(x)) dV_y = P_k(x) dV_x.
//   1D monotone rearrangement      ŷ = F_p^{-1} ∘ F_P   (F = empirical CDF, linear between samples)
//   3D Gaussian optimal transport  y = mu_p + A (x - mu_P),
//       A = S_P^{-1/2} (S_P^{1/2} S_p S_P^{1/2})^{1/2} S_P^{-1/2}   (symmetric positive definite)
//   deformation-gradient field     F(x) = [sum_k w_k dy_k ⊗ dX_k] [sum_k w_k dX_k ⊗ dX_k]^{-1},
//       w_k = psi(x - X_k), dX_k = X_k - X̄(x), dy_k = y_k - ȳ(x) (kernel-weighted least squares of
//       the deformed means y_k on the reference means X_k; exact for any affine map).
#include <Eigen/Dense>
#include <vector>

#include "cg/density/fields.hpp"
#include "cg/density/kernel.hpp"
#include "cg/io/trajectory.hpp"

namespace cg::density {

// Throws cg::Error when S_P is not positive definite.
Eigen::Matrix3d gaussian_transport(const Eigen::Matrix3d& SP, const Eigen::Matrix3d& Sp);

class MonotoneMap1D {
 public:
  // Samples of the reference and deformed distributions (any sizes >= 1).
  MonotoneMap1D(std::vector<double> ref, std::vector<double> def);
  double operator()(double x) const;

 private:
  std::vector<double> xs_, ys_;
};

// F at the sampling points (9 per point, row-major); NaN where fewer than 4 non-coplanar atoms
// fall in the kernel. Reference box href/lo for periodic images; deformed images use hdef.
std::vector<double> deformation_gradient_field(const Kernel& K, const Sampling& s, const Box& ref_box,
                                               const Box& def_box, const std::vector<double>& X,
                                               const std::vector<double>& y);

}  // namespace cg::density
