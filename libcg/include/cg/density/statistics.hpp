#pragma once
// Per-atom position statistics over frames (the P_k of docs/theory.md §3 summarised as Gaussians, §2.1).
// Positions are unwrapped with the image flags; the centre-of-mass drift relative to the first
// frame is removed (x_k -= X_cm(t) - X_cm(t0)) unless disabled.
//   mean        mu_k = <x_k>                                    [L]
//   covariance  S_k  = <(x_k - mu_k)(x_k - mu_k)^T>             [L^2] (population, 1/n)
//   stderr      of mu_k from `blocks` consecutive block means:  sd(block means)/sqrt(blocks) [L]
//   kde (optional, a second pass over the frames with add_kde) P_k on a local n^3 grid of half
//       width h centred at the atom's mean position: (1/F) sum_t psi_b(x_g - x_k(t)) with a quartic-sphere kernel of
//       radius b, each stamp normalized on the (unclipped) grid lattice, so sum_g P_g dV = fraction of P_k inside the
//       local grid (1 when it covers the samples)  [1/L^3]
#include <Eigen/Dense>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::density {

class AtomStatistics {
 public:
  // nframes: how many frames add() will see (fixes the block boundaries).
  AtomStatistics(std::vector<double> mass, std::size_t nframes, int blocks, bool remove_drift);
  void add(const Frame& f);
  // Same with the frame's unwrapped positions already computed (unwrapped_positions(f)).
  void add(const Frame& f, std::vector<double> unwrapped);
  // Enable the kernel density estimate (call before the first add()); after all add() calls,
  // pass the same frames again to add_kde().
  void enable_kde(int n, double half_width, double bandwidth);
  void add_kde(const Frame& f);
  bool kde_enabled() const { return kde_n_ > 0; }
  int kde_n() const { return kde_n_; }
  double kde_half_width() const { return kde_hw_; }
  std::vector<double> kde() const;         // N x n^3 (x slowest) [1/L^3]
  std::vector<double> kde_origin() const;  // N x 3: centre of grid cell (0,0,0) [L]
  std::size_t frames() const { return n_; }
  std::vector<double> mean() const;         // 3N
  std::vector<double> covariance() const;   // 9N (row-major 3x3 per atom)
  std::vector<double> stderr_mean() const;  // 3N (NaN when fewer than 2 blocks are filled)
  // Unwrapped, drift-corrected positions of the last frame added (3N).
  const std::vector<double>& last_positions() const { return last_; }

 private:
  void allocate();
  std::vector<double> mass_;
  std::size_t expected_, n_ = 0;
  int blocks_;
  bool drift_;
  Eigen::Vector3d com0_ = Eigen::Vector3d::Zero();
  std::vector<double> ref_, s1_, s2_, last_;    // reference positions, sums of dx, sums of dx dx^T (9)
  std::vector<std::vector<double>> block_sum_;  // per block: sums of dx
  std::vector<std::size_t> block_n_;
  int kde_n_ = 0;
  double kde_hw_ = 0, kde_b_ = 0;
  std::vector<double> kde_, kde_centre_;
  std::size_t kde_frames_ = 0;
};

// Unwrapped positions of a frame (3N), optionally with the centre of mass moved to `com_target`.
std::vector<double> unwrapped_positions(const Frame& f);
Eigen::Vector3d centre_of_mass(const std::vector<double>& x, const std::vector<double>& mass);

}  // namespace cg::density
