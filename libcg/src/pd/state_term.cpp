// The many-body state term in the engine (state_term.hpp).
#include "state_term.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "cg/core/error.hpp"

namespace cg::pd {

namespace {
using Mat3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

// Threads of a pass over n nodes (one below kOmpMinNodes, bonds.hpp).
int pass_threads(std::size_t n) { return n < kOmpMinNodes ? 1 : omp_get_max_threads(); }

// Runs body(i, acc) for every row i, each thread into its own accumulator of `width` doubles
// (zeroed), then sums the accumulators into out (width doubles).
template <class Row>
void scatter_rows(std::size_t n, std::size_t width, double* out, Row&& body) {
  const int nt = pass_threads(n);
  std::vector<double> acc(static_cast<std::size_t>(nt) * width, 0.0);
#pragma omp parallel num_threads(nt)
  {
    double* mine = &acc[static_cast<std::size_t>(omp_get_thread_num()) * width];
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) body(i, mine);
#pragma omp for schedule(static)
    for (std::size_t k = 0; k < width; ++k) {
      double s = 0;
      for (int t = 0; t < nt; ++t) s += acc[static_cast<std::size_t>(t) * width + k];
      out[k] += s;
    }
  }
}
}  // namespace

StateTerm::StateTerm(const Body& body) : N_(body.state_modulus), sigma_(body.state_stress) {
  if (!body.state) throw Error("StateTerm: the body has no state term");
}

Eigen::Vector3d StateTerm::xi(std::size_t q) const {
  const auto c = static_cast<std::size_t>(cls_[q]);
  return {table_[c], table_[nc_ + c], table_[2 * nc_ + c]};
}

Eigen::Vector3d StateTerm::eta(const Bonds& b, const ForceInput& in, std::size_t i, std::size_t q,
                               const Eigen::Vector3d& z) const {
  const auto j = static_cast<std::size_t>(b.partner[q]);
  Eigen::Vector3d e;
  for (std::size_t k = 0; k < 3; ++k) {
    const auto c = static_cast<int>(k);
    e[c] = in.per.nearest_to(k, in.x[3 * j + k] - in.x[3 * i + k], z[c]) - z[c];
  }
  return e;
}

void StateTerm::setup(const Bonds& b, const ForceInput& in, const std::int32_t* cls, const double* table,
                      std::size_t nc) {
  cls_ = cls;
  table_ = table;
  nc_ = nc;
  std::vector<double> M(9 * in.n, 0.0);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q);
      const Mat3 zz = z * z.transpose();
      Eigen::Map<Mat3>(&M[9 * i]) += in.vol[j] * zz;
      Eigen::Map<Mat3>(&M[9 * j]) += in.vol[i] * zz;
    }
  minv_.assign(9 * in.n, 0.0);
  q_.assign(9 * in.n, 0.0);
  for (std::size_t i = 0; i < in.n; ++i) {
    const Eigen::Map<const Mat3> Mi(&M[9 * i]);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Mi);
    // The pseudo-inverse: a node whose bonds span fewer than 3 directions (a one-layer slab, a
    // node without bonds) gets the gradient within their span only (none without bonds).
    const double top = es.eigenvalues().maxCoeff();
    Eigen::Vector3d inv = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      if (top > 0 && es.eigenvalues()[k] > 1e-10 * top) inv[k] = 1.0 / es.eigenvalues()[k];
    Eigen::Map<Mat3> minv(&minv_[9 * i]);
    minv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  }
  asymmetric_ = asymmetric_nodes(b, in);
  balanced_ = b.broken_count() == 0 && std::none_of(asymmetric_.begin(), asymmetric_.end(), [](auto f) { return f; });
}

std::vector<std::uint8_t> StateTerm::asymmetric_nodes(const Bonds& b, const ForceInput& in) const {
  // Per node, the quantized (xi, V_partner) of its intact bonds, both directions; the family is
  // centrosymmetric when the sorted list equals the sorted list of (-xi, V).
  double len = 0, vmax = 0;
  for (std::size_t q = 0; q < b.size(); ++q) len = std::max(len, xi(q).norm());
  for (std::size_t i = 0; i < in.n; ++i) vmax = std::max(vmax, in.vol[i]);
  const double qx = 1e-9 * std::max(len, 1e-300), qv = 1e-9 * std::max(vmax, 1e-300);
  using Key = std::array<long long, 4>;
  auto key = [&](const Eigen::Vector3d& v, double V) {
    return Key{std::llround(v[0] / qx), std::llround(v[1] / qx), std::llround(v[2] / qx), std::llround(V / qv)};
  };
  std::vector<std::vector<Key>> fam(in.n);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q);
      fam[i].push_back(key(z, in.vol[j]));
      fam[j].push_back(key(-z, in.vol[i]));
    }
  std::vector<std::uint8_t> out(in.n, 0);
  for (std::size_t i = 0; i < in.n; ++i) {
    std::vector<Key>& f = fam[i];
    std::vector<Key> neg = f;
    for (auto& k : neg) k = {-k[0], -k[1], -k[2], k[3]};
    std::sort(f.begin(), f.end());
    std::sort(neg.begin(), neg.end());
    out[i] = f != neg ? 1 : 0;
  }
  return out;
}

void StateTerm::gradients(const Bonds& b, const ForceInput& in, double* w) const {
  std::fill(q_.begin(), q_.end(), 0.0);
  scatter_rows(in.n, 9 * in.n, q_.data(), [&](std::size_t i, double* G) {
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q), e = eta(b, in, i, q, z);
      Eigen::Map<Mat3>(G + 9 * i) += in.vol[j] * e * (Eigen::Map<const Mat3>(&minv_[9 * i]) * z).transpose();
      Eigen::Map<Mat3>(G + 9 * j) += in.vol[i] * e * (Eigen::Map<const Mat3>(&minv_[9 * j]) * z).transpose();
    }
  });
  const auto n = static_cast<std::ptrdiff_t>(in.n);
#pragma omp parallel for schedule(static) num_threads(pass_threads(in.n))
  for (std::ptrdiff_t s = 0; s < n; ++s) {
    const auto i = static_cast<std::size_t>(s);
    const Eigen::Map<const Eigen::Matrix<double, 9, 1>> g(&q_[9 * i]);  // (ab) = 3 a + b: row-major G
    const Eigen::Matrix<double, 9, 1> Ng = N_ * g;
    if (w) w[i] += (sigma_.array() * Eigen::Map<const Mat3>(&q_[9 * i]).array()).sum() + 0.5 * g.dot(Ng);
    const Mat3 P = sigma_ + Eigen::Map<const Mat3>(Ng.data());
    Eigen::Map<Mat3> Q(&q_[9 * i]);
    Q = P * Eigen::Map<const Mat3>(&minv_[9 * i]);
  }
}

void StateTerm::add(const Bonds& b, const ForceInput& in, ForceOutput& out) {
  gradients(b, in, out.energy);
  const bool virial = out.energy != nullptr;
  std::vector<double> sums(3 * in.n + 6, 0.0);  // forces, then the virial
  const std::size_t vw = 3 * in.n;
  scatter_rows(in.n, sums.size(), sums.data(), [&](std::size_t i, double* acc) {
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q);
      const Eigen::Vector3d g = (Eigen::Map<const Mat3>(&q_[9 * i]) + Eigen::Map<const Mat3>(&q_[9 * j])) * z;
      for (int k = 0; k < 3; ++k) {
        acc[3 * i + static_cast<std::size_t>(k)] += in.vol[j] * g[k];
        acc[3 * j + static_cast<std::size_t>(k)] -= in.vol[i] * g[k];
      }
      if (!virial) continue;
      const Eigen::Vector3d d = eta(b, in, i, q, z) + z;
      const double vv = -in.vol[i] * in.vol[j];
      acc[vw + 0] += vv * g[0] * d[0];
      acc[vw + 1] += vv * g[1] * d[1];
      acc[vw + 2] += vv * g[2] * d[2];
      acc[vw + 3] += vv * 0.5 * (g[0] * d[1] + g[1] * d[0]);
      acc[vw + 4] += vv * 0.5 * (g[0] * d[2] + g[2] * d[0]);
      acc[vw + 5] += vv * 0.5 * (g[1] * d[2] + g[2] * d[1]);
    }
  });
  for (std::size_t k = 0; k < vw; ++k) out.f[k] += sums[k];
  for (std::size_t k = 0; k < 6; ++k) out.virial[k] += sums[vw + k];
}

void StateTerm::pair_forces(const Bonds& b, const ForceInput& in, PairForces& out) const {
  gradients(b, in, nullptr);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q);
      const Eigen::Vector3d g = (Eigen::Map<const Mat3>(&q_[9 * i]) + Eigen::Map<const Mat3>(&q_[9 * j])) * z;
      out.add(i, j, g.data(), z.data());
    }
}

void StateTerm::add_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const {
  std::vector<double> s(in.n, 0.0);
  std::vector<std::uint8_t> reach = asymmetric_;
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const Eigen::Vector3d z = xi(q);
      s[i] += in.vol[j] * (Eigen::Map<const Mat3>(&minv_[9 * i]) * z).norm();
      s[j] += in.vol[i] * (Eigen::Map<const Mat3>(&minv_[9 * j]) * z).norm();
      if (asymmetric_[i]) reach[j] = 1;
      if (asymmetric_[j]) reach[i] = 1;
    }
  const double n = N_.norm();
  for (std::size_t i = 0; i < in.n; ++i)
    if (reach[i]) k[i] += n * s[i] * s[i];
}

}  // namespace cg::pd
