#include "cg/density/statistics.hpp"

#include <cmath>
#include <limits>

#include "cg/core/error.hpp"

namespace cg::density {

std::vector<double> unwrapped_positions(const Frame& f) {
  const std::size_t N = f.x.size() / 3;
  std::vector<double> x(f.x);
  if (f.image.empty()) return x;
  const Eigen::Matrix3d h = f.box.h();  // x + h n, as Frame::unwrapped, with h formed once
#pragma omp parallel for schedule(static) if (N > 200000)
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Vector3d p = Eigen::Vector3d(f.x[3 * i], f.x[3 * i + 1], f.x[3 * i + 2]) +
                              h * Eigen::Vector3d(f.image[3 * i], f.image[3 * i + 1], f.image[3 * i + 2]);
    x[3 * i] = p[0], x[3 * i + 1] = p[1], x[3 * i + 2] = p[2];
  }
  return x;
}

Eigen::Vector3d centre_of_mass(const std::vector<double>& x, const std::vector<double>& m) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double M = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    c += m[i] * Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    M += m[i];
  }
  return M > 0 ? Eigen::Vector3d(c / M) : c;
}

AtomStatistics::AtomStatistics(std::vector<double> mass, std::size_t nframes, int blocks, bool remove_drift)
    : mass_(std::move(mass)), expected_(nframes), blocks_(blocks), drift_(remove_drift) {
  if (blocks_ < 1) throw UsageError("statistics.blocks must be >= 1");
  block_n_.assign(blocks_, 0);
}

// The sums are allocated by the first frame: a run without per-atom statistics never touches
// their (12 + 3 x blocks) x 8 B per atom.
void AtomStatistics::allocate() {
  const std::size_t N = mass_.size();
  s1_.assign(3 * N, 0.0);
  s2_.assign(9 * N, 0.0);
  block_sum_.assign(blocks_, std::vector<double>(3 * N, 0.0));
}

void AtomStatistics::add(const Frame& f) { add(f, unwrapped_positions(f)); }

void AtomStatistics::add(const Frame& f, std::vector<double> unwrapped) {
  const std::size_t N = mass_.size();
  if (f.x.size() != 3 * N || unwrapped.size() != 3 * N) throw Error("statistics: frame atom count does not match");
  if (n_ == 0) allocate();
  last_ = std::move(unwrapped);
  const Eigen::Vector3d com = centre_of_mass(last_, mass_);
  if (n_ == 0) {
    com0_ = com;
    ref_ = last_;
  }
  const Eigen::Vector3d shift = drift_ ? Eigen::Vector3d(com - com0_) : Eigen::Vector3d::Zero();
  const std::size_t b = std::min<std::size_t>(blocks_ - 1, expected_ ? n_ * blocks_ / expected_ : 0);
  // One pass: drift removal, sums of dx, block sums, sums of dx dx^T (raw pointers: no aliasing).
  double* __restrict X = last_.data();
  const double* __restrict R = ref_.data();
  double* __restrict S1 = s1_.data();
  double* __restrict B = block_sum_[b].data();
  double* __restrict S2 = s2_.data();
  const bool drift = drift_;
#pragma omp parallel for schedule(static) if (N > 200000)
  for (std::size_t i = 0; i < N; ++i) {
    double dx[3];
    for (int k = 0; k < 3; ++k) {
      if (drift) X[3 * i + k] -= shift[k];
      dx[k] = X[3 * i + k] - R[3 * i + k];
    }
    for (int k = 0; k < 3; ++k) {
      S1[3 * i + k] += dx[k];
      B[3 * i + k] += dx[k];
      for (int l = 0; l < 3; ++l) S2[9 * i + 3 * k + l] += dx[k] * dx[l];
    }
  }
  ++block_n_[b];
  ++n_;
}

void AtomStatistics::add_kde(const Frame& f) {
  if (kde_n_ <= 0) return;
  const std::size_t N = mass_.size();
  if (n_ == 0) throw Error("statistics: add_kde before the statistics pass");
  if (kde_centre_.empty()) kde_centre_ = mean();
  std::vector<double> x = unwrapped_positions(f);
  if (drift_) {
    const Eigen::Vector3d shift = centre_of_mass(x, mass_) - com0_;
    for (std::size_t i = 0; i < N; ++i)
      for (int k = 0; k < 3; ++k) x[3 * i + k] -= shift[k];
  }
  ++kde_frames_;
  const int n = kde_n_;
  const double h = 2 * kde_hw_ / n, R = kde_b_, iR2 = 1.0 / (R * R), dV = h * h * h;
  const std::size_t n3 = static_cast<std::size_t>(n) * n * n;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < N; ++i) {
    // grid point (a,b,c) at ref + (-hw + (a + 1/2) h, ...); stamp over the unclipped lattice
    double u[3];
    long lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      u[k] = x[3 * i + k] - kde_centre_[3 * i + k] + kde_hw_;  // position in grid coordinates [0, 2hw)
      lo[k] = static_cast<long>(std::ceil((u[k] - R) / h - 0.5));
      hi[k] = static_cast<long>(std::floor((u[k] + R) / h - 0.5));
    }
    double sum = 0;
    for (long a = lo[0]; a <= hi[0]; ++a)
      for (long b2 = lo[1]; b2 <= hi[1]; ++b2)
        for (long c = lo[2]; c <= hi[2]; ++c) {
          const double dx = (a + 0.5) * h - u[0], dy = (b2 + 0.5) * h - u[1], dz = (c + 0.5) * h - u[2];
          const double q = 1 - (dx * dx + dy * dy + dz * dz) * iR2;
          if (q > 0) sum += q * q;
        }
    if (!(sum > 0)) continue;
    const double scale = 1.0 / (sum * dV);
    double* out = &kde_[i * n3];
    for (long a = std::max(0L, lo[0]); a <= std::min<long>(n - 1, hi[0]); ++a)
      for (long b2 = std::max(0L, lo[1]); b2 <= std::min<long>(n - 1, hi[1]); ++b2)
        for (long c = std::max(0L, lo[2]); c <= std::min<long>(n - 1, hi[2]); ++c) {
          const double dx = (a + 0.5) * h - u[0], dy = (b2 + 0.5) * h - u[1], dz = (c + 0.5) * h - u[2];
          const double q = 1 - (dx * dx + dy * dy + dz * dz) * iR2;
          if (q > 0) out[(a * n + b2) * n + c] += q * q * scale;
        }
  }
}

void AtomStatistics::enable_kde(int n, double half_width, double bandwidth) {
  if (n_ > 0) throw Error("statistics: enable_kde after frames were added");
  if (n < 1 || !(half_width > 0) || !(bandwidth > 0)) throw UsageError("statistics: bad kde parameters");
  if (bandwidth < 2 * half_width / n)
    throw UsageError("statistics.kde_bandwidth must be at least the kde grid spacing (2 kde_half_width / n)");
  kde_n_ = n;
  kde_hw_ = half_width;
  kde_b_ = bandwidth;
  kde_.assign(mass_.size() * static_cast<std::size_t>(n) * n * n, 0.0);
}

std::vector<double> AtomStatistics::kde() const {
  std::vector<double> k = kde_;
  const double inv = kde_frames_ ? 1.0 / static_cast<double>(kde_frames_) : 0.0;
  for (double& v : k) v *= inv;
  return k;
}

std::vector<double> AtomStatistics::kde_origin() const {
  std::vector<double> o(ref_.size());
  const double h = 2 * kde_hw_ / kde_n_;
  const std::vector<double> c = kde_centre_.empty() ? mean() : kde_centre_;
  for (std::size_t i = 0; i < o.size(); ++i) o[i] = c[i] - kde_hw_ + 0.5 * h;
  return o;
}

std::vector<double> AtomStatistics::mean() const {
  std::vector<double> m(3 * mass_.size(), std::numeric_limits<double>::quiet_NaN());
  if (n_ == 0) return m;
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = ref_[i] + s1_[i] / static_cast<double>(n_);
  return m;
}

std::vector<double> AtomStatistics::covariance() const {
  const std::size_t N = mass_.size();
  std::vector<double> c(9 * N, std::numeric_limits<double>::quiet_NaN());
  if (n_ == 0) return c;
  const double n = static_cast<double>(n_);
  for (std::size_t i = 0; i < N; ++i)
    for (int k = 0; k < 3; ++k)
      for (int l = 0; l < 3; ++l)
        c[9 * i + 3 * k + l] = s2_[9 * i + 3 * k + l] / n - (s1_[3 * i + k] / n) * (s1_[3 * i + l] / n);
  return c;
}

std::vector<double> AtomStatistics::stderr_mean() const {
  std::vector<double> e(3 * mass_.size(), std::numeric_limits<double>::quiet_NaN());
  int filled = 0;
  for (int b = 0; b < blocks_; ++b) filled += block_n_[b] > 0;
  if (filled < 2) return e;
  for (std::size_t i = 0; i < e.size(); ++i) {
    double s = 0, s2 = 0;
    for (int b = 0; b < blocks_; ++b) {
      if (!block_n_[b]) continue;
      const double m = block_sum_[b][i] / static_cast<double>(block_n_[b]);
      s += m;
      s2 += m * m;
    }
    const double mean = s / filled, var = std::max(0.0, (s2 - filled * mean * mean) / (filled - 1));
    e[i] = std::sqrt(var / filled);
  }
  return e;
}

}  // namespace cg::density
