#include "cg/density/conformance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "cg/core/error.hpp"

namespace cg::density {

namespace {
Eigen::Matrix3d sym_pow(const Eigen::Matrix3d& S, double p) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (S + S.transpose()));
  Eigen::Vector3d ev = es.eigenvalues();
  for (int k = 0; k < 3; ++k) ev[k] = std::pow(std::max(ev[k], 0.0), p);
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}
}  // namespace

Eigen::Matrix3d gaussian_transport(const Eigen::Matrix3d& SP, const Eigen::Matrix3d& Sp) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (SP + SP.transpose()));
  if (!(es.eigenvalues().minCoeff() > 1e-14 * std::max(1e-300, es.eigenvalues().maxCoeff())))
    throw Error("conformance: reference covariance is not positive definite");
  const Eigen::Matrix3d h = sym_pow(SP, 0.5), hi = sym_pow(SP, -0.5);
  return hi * sym_pow(h * Sp * h, 0.5) * hi;
}

MonotoneMap1D::MonotoneMap1D(std::vector<double> ref, std::vector<double> def) {
  if (ref.empty() || def.empty()) throw Error("monotone map: empty sample set");
  std::sort(ref.begin(), ref.end());
  std::sort(def.begin(), def.end());
  // Quantile levels (i + 1/2)/n of the reference; deformed quantile function at those levels.
  const std::size_t n = ref.size(), m = def.size();
  xs_ = ref;
  ys_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double q = (i + 0.5) / n * m - 0.5;  // position in the deformed sample order
    if (q <= 0)
      ys_[i] = def.front();
    else if (q >= m - 1)
      ys_[i] = def.back();
    else {
      const std::size_t k = static_cast<std::size_t>(q);
      const double t = q - k;
      ys_[i] = (1 - t) * def[k] + t * def[k + 1];
    }
  }
}

double MonotoneMap1D::operator()(double x) const {
  if (xs_.size() == 1) return ys_[0] + (x - xs_[0]);
  auto it = std::upper_bound(xs_.begin(), xs_.end(), x);
  std::size_t hi = static_cast<std::size_t>(it - xs_.begin());
  hi = std::clamp<std::size_t>(hi, 1, xs_.size() - 1);
  const std::size_t lo = hi - 1;
  const double dx = xs_[hi] - xs_[lo];
  if (dx == 0) return ys_[lo];
  return ys_[lo] + (ys_[hi] - ys_[lo]) * (x - xs_[lo]) / dx;  // linear (extrapolated at the ends)
}

std::vector<double> deformation_gradient_field(const Kernel& K, const Sampling& s, const Box& rb, const Box& db,
                                               const std::vector<double>& X, const std::vector<double>& y) {
  const std::size_t N = X.size() / 3, P = s.size();
  if (y.size() != X.size()) throw Error("conformance: reference and deformed atom sets differ in size");
  const Eigen::Matrix3d Hr = rb.h(), Hri = Hr.inverse(), Hd = db.h();
  std::vector<double> F(9 * P, std::numeric_limits<double>::quiet_NaN());
#pragma omp parallel for schedule(static)
  for (std::size_t p = 0; p < P; ++p) {
    const Eigen::Vector3d xp = s.position(p, rb);
    double W = 0;
    Eigen::Vector3d Xb = Eigen::Vector3d::Zero(), yb = Eigen::Vector3d::Zero();
    std::vector<std::pair<double, std::pair<Eigen::Vector3d, Eigen::Vector3d>>> nb;
    for (std::size_t k = 0; k < N; ++k) {
      const Eigen::Vector3d Xk(X[3 * k], X[3 * k + 1], X[3 * k + 2]), yk(y[3 * k], y[3 * k + 1], y[3 * k + 2]);
      Eigen::Vector3d ds = Hri * (Xk - xp);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c)
        if (rb.periodic[c]) n[c] = std::round(ds[c]);
      const Eigen::Vector3d Xi = Xk - Hr * n, yi = yk - Hd * n;
      const double w = K(Xi - xp);
      if (w <= 0) continue;
      nb.push_back({w, {Xi, yi}});
      W += w;
      Xb += w * Xi;
      yb += w * yi;
    }
    if (nb.size() < 4) continue;
    Xb /= W;
    yb /= W;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero(), B = Eigen::Matrix3d::Zero();
    for (const auto& [w, q] : nb) {
      const Eigen::Vector3d dX = q.first - Xb, dy = q.second - yb;
      A += w * dy * dX.transpose();
      B += w * dX * dX.transpose();
    }
    Eigen::FullPivLU<Eigen::Matrix3d> lu(B);
    if (lu.rank() < 3) continue;
    const Eigen::Matrix3d Fp = A * lu.inverse();
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) F[9 * p + 3 * a + b] = Fp(a, b);
  }
  return F;
}

}  // namespace cg::density
