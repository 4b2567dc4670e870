#pragma once
// Per-atom position statistics over frames (the P_k of THEORY.md §1 summarised as Gaussians).
// Positions are unwrapped with the image flags; the centre-of-mass drift relative to the first
// frame is removed (x_k -= X_cm(t) - X_cm(t0)) unless disabled.
//   mean        mu_k = <x_k>                                    [L]
//   covariance  S_k  = <(x_k - mu_k)(x_k - mu_k)^T>             [L^2] (population, 1/n)
//   stderr      of mu_k from `blocks` consecutive block means:  sd(block means)/sqrt(blocks) [L]
#include <Eigen/Dense>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::density {

class AtomStatistics {
 public:
  // nframes: how many frames add() will see (fixes the block boundaries).
  AtomStatistics(std::vector<double> mass, std::size_t nframes, int blocks, bool remove_drift);
  void add(const Frame& f);
  std::size_t frames() const { return n_; }
  std::vector<double> mean() const;        // 3N
  std::vector<double> covariance() const;  // 9N (row-major 3x3 per atom)
  std::vector<double> stderr_mean() const; // 3N (NaN when fewer than 2 blocks are filled)
  // Unwrapped, drift-corrected positions of the last frame added (3N).
  const std::vector<double>& last_positions() const { return last_; }

 private:
  std::vector<double> mass_;
  std::size_t expected_, n_ = 0;
  int blocks_;
  bool drift_;
  Eigen::Vector3d com0_ = Eigen::Vector3d::Zero();
  std::vector<double> ref_, s1_, s2_, last_;     // reference positions, sums of dx, sums of dx dx^T (9)
  std::vector<std::vector<double>> block_sum_;   // per block: sums of dx
  std::vector<std::size_t> block_n_;
};

// Unwrapped positions of a frame (3N), optionally with the centre of mass moved to `com_target`.
std::vector<double> unwrapped_positions(const Frame& f);
Eigen::Vector3d centre_of_mass(const std::vector<double>& x, const std::vector<double>& mass);

}  // namespace cg::density
