#pragma once
// Crystals, and finding the lattice of periodic points (atoms' mean positions, PD nodes).
//   A crystal is a primitive cell P (columns p_j [L]) with basis sites tau_b [L], masses m_b [M]:
//   site (R, b) sits at tau_b + R, R = P r, r in Z^d. A periodic box H (columns h_j) holding it is
//   a supercell H = P M with an integer matrix M; the cells of the box are r modulo M Z^d.
//
// find_lattice: the translations t that map every point onto a point of the same class (within
// tol [L], through the box's periodicity) form a lattice containing the box vectors. Its
// successive minima (shortest valid t, shortest one independent of it by more than 2 tol, ...)
// are a basis of it in d <= 3 dimensions, so P is built from them (each refined to the mean
// matched displacement, exact for a periodic set even when positions are noisy, then snapped to
// H = P M). Sites and cells come from walking the matched translations point to point (an orbit
// is a basis site b, a step along p_k adds e_k to the cell r), so a long-wave drift of noisy mean
// positions does not matter; tau_b is the mean of x - P r over the site. Every site must be
// occupied once per cell; 16 or more points with no translation smaller than the box are
// refused (defects or disorder). Cost: O(N) per tested translation with a spatial hash
// (invalid translations fail at their first unmatched point), O(N d) for the walk.
//
// Smith normal form U M V = D = diag(d_0, d_1, d_2) (U, V unimodular): r -> s = U r mod D is an
// isomorphism of the box's cells onto a d_0 x d_1 x d_2 grid, so a field over the cells is
// Fourier transformed by one FFT of that grid, and a commensurate wave vector q has grid
// frequency m_j = d_j w_j / (2 pi), w = (P U^-1)^T q (integers).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/io/trajectory.hpp"

namespace cg::dispersion {

struct Crystal {
  std::string units = "lj";
  int dimension = 3;
  Eigen::Matrix3d cell = Eigen::Matrix3d::Identity();  // primitive vectors as columns [L]
  std::vector<Eigen::Vector3d> tau;                    // basis sites [L]
  std::vector<double> mass;                            // [M]
  std::vector<int> species;                            // LAMMPS types (0: not atoms)
  std::size_t nbasis() const { return tau.size(); }
  double cell_measure() const;  // |p_0| (1D), |p_0 x p_1| (2D), |det P| (3D)
};

struct LatticeMap {
  Crystal crystal;
  std::vector<int> basis;                                   // per point
  std::vector<Eigen::Vector3i> cell;                        // per point: r
  std::vector<std::size_t> representative;                  // per basis site: the point with r = 0
  Eigen::Matrix3i supercell = Eigen::Matrix3i::Identity();  // M (H = P M)
  std::size_t ncells() const;                               // |det M|
};

struct LatticeInput {
  Box box;
  int dimension = 3;
  const std::vector<double>* x = nullptr;  // 3N [L]
  std::vector<int> cls;                    // N class labels (points of one class are alike)
  std::vector<double> mass;                // N [M]
  std::vector<int> species;                // N (or empty)
  double tol = 0;                          // [L]
  std::string where;                       // names the input in messages
};

// Throws cg::Error (naming `where`) when the points are not periodic or do not fill the sites
// one to one.
LatticeMap find_lattice(const LatticeInput& in);
// The box itself as the cell (every point its own basis site): always valid, 3N branches.
LatticeMap box_as_cell(const LatticeInput& in);

// Default position tolerance: 0.15 (V/N)^(1/d), V the box measure in d dimensions (well below
// half a nearest-neighbour distance; thermal noise of mean positions is ~0.01-0.05 of it).
double default_tolerance(const Box& box, int dimension, std::size_t npoints);

struct SmithForm {
  Eigen::Matrix3i U = Eigen::Matrix3i::Identity(), V = Eigen::Matrix3i::Identity();
  std::array<int, 3> d{1, 1, 1};
};
// Throws cg::Error for a singular M.
SmithForm smith_normal_form(const Eigen::Matrix3i& M);

// The cell grid of a LatticeMap: grid index of a cell, and of a commensurate wave vector.
class CellGrid {
 public:
  explicit CellGrid(const LatticeMap& map);
  const std::array<int, 3>& shape() const { return sf_.d; }
  std::size_t size() const { return static_cast<std::size_t>(sf_.d[0]) * sf_.d[1] * sf_.d[2]; }
  // Row-major (FFTW) index (s0 d1 + s1) d2 + s2 of cell r.
  std::size_t index(const Eigen::Vector3i& r) const;
  // FFTW forward-transform index of q [1/L]; false when q is not commensurate with the box.
  bool frequency(const Eigen::Vector3d& q, std::size_t& idx) const;

 private:
  SmithForm sf_;
  Eigen::Matrix3d w_;  // (P U^-1)^T / 2 pi
};

}  // namespace cg::dispersion
