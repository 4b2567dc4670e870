#include "cg/dispersion/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <tuple>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"

namespace cg::dispersion {

double ForceConstants::asr_violation() const {
  if (onsite_raw.empty()) return 0;
  std::vector<Eigen::Matrix3d> sum(crystal.nbasis(), Eigen::Matrix3d::Zero());
  for (const auto& t : terms) sum[static_cast<std::size_t>(t.a)] += t.phi;
  double v = 0;
  for (std::size_t a = 0; a < sum.size(); ++a) {
    const double ref = onsite_raw[a].norm();
    if (ref > 0) v = std::max(v, (onsite_raw[a] + sum[a]).norm() / ref);
  }
  return v;
}

Eigen::MatrixXcd dynamical_matrix(const ForceConstants& fc, const Eigen::Vector3d& q) {
  const int d = fc.crystal.dimension;
  const auto n = static_cast<Eigen::Index>(fc.crystal.nbasis());
  const Eigen::Index N = n * d;
  Eigen::MatrixXcd P = Eigen::MatrixXcd::Zero(N, N);
  // Row sums at q = 0 of the hermitized off-site constants: 1/2 (sum_(a,.) Phi + sum_(.,a) Phi^T).
  std::vector<Eigen::Matrix3d> S(static_cast<std::size_t>(n), Eigen::Matrix3d::Zero());
  for (const auto& t : fc.terms) {
    const std::complex<double> ph = std::polar(1.0, q.dot(t.d));
    P.block(t.a * d, t.b * d, d, d) += ph * t.phi.topLeftCorner(d, d).cast<std::complex<double>>();
    S[static_cast<std::size_t>(t.a)] += 0.5 * t.phi;
    S[static_cast<std::size_t>(t.b)] += 0.5 * t.phi.transpose();
  }
  Eigen::MatrixXcd D = 0.5 * (P + P.adjoint());
  for (Eigen::Index a = 0; a < n; ++a) {
    const Eigen::Matrix3d& s = S[static_cast<std::size_t>(a)];
    const Eigen::Matrix3d on = -0.5 * (s + s.transpose());
    D.block(a * d, a * d, d, d) += on.topLeftCorner(d, d).cast<std::complex<double>>();
  }
  const double ftm2v = cg::units(fc.crystal.units).ftm2v;
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      D.block(a * d, b * d, d, d) *= ftm2v / std::sqrt(fc.crystal.mass[static_cast<std::size_t>(a)] *
                                                       fc.crystal.mass[static_cast<std::size_t>(b)]);
  return D;
}

void eigen_modes(const Eigen::MatrixXcd& D, Eigen::VectorXd& omega, Eigen::MatrixXcd& vectors) {
  if (!D.allFinite()) throw Error("dynamical matrix has non-finite entries (force constants or masses?)");
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd> es(D);
  if (es.info() != Eigen::Success) throw Error("the eigenvalue solver did not converge");
  omega = es.eigenvalues().unaryExpr([](double l) { return l >= 0 ? std::sqrt(l) : -std::sqrt(-l); });
  vectors = es.eigenvectors();
}

std::vector<int> connect_modes(const Eigen::MatrixXcd& prev, const Eigen::MatrixXcd& next) {
  const auto n = static_cast<int>(prev.cols());
  const Eigen::MatrixXd O = (prev.adjoint() * next).cwiseAbs2();
  std::vector<std::tuple<double, int, int>> pairs;
  pairs.reserve(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) pairs.emplace_back(O(i, j), i, j);
  std::stable_sort(pairs.begin(), pairs.end(),
                   [](const auto& x, const auto& y) { return std::get<0>(x) > std::get<0>(y); });
  std::vector<int> perm(static_cast<std::size_t>(n), -1);
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  int left = n;
  for (const auto& [o, i, j] : pairs) {
    if (perm[static_cast<std::size_t>(i)] >= 0 || used[static_cast<std::size_t>(j)]) continue;
    perm[static_cast<std::size_t>(i)] = j;
    used[static_cast<std::size_t>(j)] = 1;
    if (--left == 0) break;
  }
  return perm;
}

Curve solve_bands(const ForceConstants& fc, const std::vector<KPoint>& points, bool connect) {
  Curve c;
  c.units = fc.crystal.units;
  c.crystal = fc.crystal;
  c.nbranch = fc.crystal.nbasis() * static_cast<std::size_t>(fc.crystal.dimension);
  c.points = points;
  c.omega.resize(points.size() * c.nbranch);
  Eigen::MatrixXcd prev;
  for (std::size_t p = 0; p < points.size(); ++p) {
    Eigen::VectorXd w;
    Eigen::MatrixXcd e;
    eigen_modes(dynamical_matrix(fc, points[p].q), w, e);
    std::vector<int> perm(c.nbranch);
    for (std::size_t j = 0; j < c.nbranch; ++j) perm[j] = static_cast<int>(j);
    // A new line of the path: a segment starting where the previous point is not (a '|' break).
    const bool line_start =
        p == 0 || (points[p].segment != points[p - 1].segment && points[p].t == 0 && points[p].q != points[p - 1].q);
    if (connect && !line_start) perm = connect_modes(prev, e);
    Eigen::MatrixXcd ordered(e.rows(), e.cols());
    for (std::size_t j = 0; j < c.nbranch; ++j) {
      ordered.col(static_cast<Eigen::Index>(j)) = e.col(perm[j]);
      c.omega[p * c.nbranch + j] = w[perm[j]];
    }
    prev = ordered;
  }
  return c;
}

}  // namespace cg::dispersion
