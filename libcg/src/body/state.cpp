// The many-body state term of a linear-bond body (cg/body/state.hpp).
#include "cg/body/state.hpp"

#include <sstream>

#include "cg/core/error.hpp"

namespace cg::body {

namespace {
// Voigt index of a symmetric pair: xx yy zz yz xz xy.
int voigt(int i, int j) {
  if (i == j) return i;
  return 6 - i - j;  // (1,2) -> 3, (0,2) -> 4, (0,1) -> 5
}

// Position of Voigt entry (a, b) among the 21 unknowns (upper triangle, row by row).
int unknown(int a, int b) {
  if (a > b) std::swap(a, b);
  return a * 6 - a * (a - 1) / 2 + (b - a);
}
}  // namespace

Eigen::Matrix<double, 9, 9> bond_elastic_tensor(const Body& b) {
  Eigen::Matrix<double, 9, 9> c = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const double w = 0.5 * b.volume[i] * b.volume[static_cast<std::size_t>(b.partner[k])];
      const double* z = &b.zeta[3 * k];
      const double* C = &b.C[9 * k];
      for (int p = 0; p < 3; ++p)
        for (int j = 0; j < 3; ++j)
          for (int q = 0; q < 3; ++q)
            for (int l = 0; l < 3; ++l) c(3 * p + j, 3 * q + l) += w * C[3 * p + q] * z[j] * z[l];
    }
  return c / b.total_volume();
}

Eigen::Matrix3d bond_reference_stress(const Body& b) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const double w = 0.5 * b.volume[i] * b.volume[static_cast<std::size_t>(b.partner[k])];
      const Eigen::Map<const Eigen::Vector3d> f0(&b.f0[3 * k]), z(&b.zeta[3 * k]);
      s += w * f0 * z.transpose();
    }
  return s / b.total_volume();
}

StateFit fit_state(const Eigen::Matrix<double, 9, 9>& A, const Eigen::Matrix3d& sigma) {
  Eigen::Matrix<double, 81, 21> M = Eigen::Matrix<double, 81, 21>::Zero();
  Eigen::Matrix<double, 81, 1> r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) {
          const int row = 27 * i + 9 * j + 3 * k + l;
          M(row, unknown(voigt(i, j), voigt(k, l))) += 0.5;
          M(row, unknown(voigt(i, l), voigt(k, j))) += 0.5;
          r[row] = A(3 * i + j, 3 * k + l) - (i == k ? sigma(j, l) : 0.0);
        }
  const Eigen::Matrix<double, 21, 1> p = M.completeOrthogonalDecomposition().solve(r);
  StateFit f;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) f.voigt(a, b) = p[unknown(a, b)];
  const double scale = std::max(r.norm(), 1e-300);
  f.residual = (M * p - r).norm() / scale;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) {
          const double AA = f.voigt(voigt(i, j), voigt(k, l)) + (i == k ? sigma(j, l) : 0.0);
          f.modulus(3 * i + j, 3 * k + l) = AA - A(3 * i + j, 3 * k + l);
        }
  f.modulus = (0.5 * (f.modulus + f.modulus.transpose())).eval();
  return f;
}

StateFit add_state_term(Body& b, const Eigen::Matrix3d& reference_stress) {
  if (b.dimension != 3) throw Error(b.source + ": the state term is implemented for 3D bodies only");
  if (!b.has_bonds() || b.nbonds() == 0) throw Error(b.source + ": the state term needs the body's bonds");
  if (!reference_stress.allFinite()) throw Error(b.source + ": the reference stress is not finite");
  const Eigen::Matrix3d sym = 0.5 * (reference_stress + reference_stress.transpose());
  const StateFit f = fit_state(bond_elastic_tensor(b), sym);
  b.state = true;
  b.state_modulus = f.modulus;
  b.state_stress = sym - bond_reference_stress(b);
  const auto& C = f.voigt;
  std::ostringstream h;
  h.precision(6);
  h << "cg-body: state term for the crystal's C11 " << (C(0, 0) + C(1, 1) + C(2, 2)) / 3 << ", C12 "
    << (C(0, 1) + C(0, 2) + C(1, 2)) / 3 << ", C44 " << (C(3, 3) + C(4, 4) + C(5, 5)) / 3
    << " (Voigt, about the reference stress " << sym.trace() / 3 << " mean), fit residual " << f.residual;
  b.history.push_back(h.str());
  return f;
}

}  // namespace cg::body
