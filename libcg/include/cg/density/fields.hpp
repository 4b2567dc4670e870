#pragma once
// Hardy fields of one frame at sampling points (a regular grid over the box, or given points).
//   rho(x) = sum_a m_a psi(x - x_a)                 mass density      [M/L^3]
//   n(x)   = sum_a psi(x - x_a)                     number density    [1/L^3]
//   p(x)   = sum_a m_a v_a psi(x - x_a)             momentum density  [M/(L^2 T)], v = p/rho
//   k(x)   = mvv2e/2 sum_a m_a |v_a|^2 psi          kinetic energy density (with streaming) [E/L^3]
//   u(x)   = sum_a e_a psi(x - x_a)                 potential energy density, e_a per-atom share
//   sigma_V(x) = -1/2 sum_{a≠b} f_ab ⊗ x_ab B(x; a, b) nktv2p      potential (virial) stress [P]
//   sigma_K(x) = -mvv2e nktv2p sum_a m_a (v_a - v(x)) ⊗ (v_a - v(x)) psi(x - x_a)     [P]
//   sigma = sigma_V + sigma_K  (tension positive);  T(x) = -tr(sigma_K) / (3 k_B n(x) nktv2p)
// Periodic images are included along periodic box directions (orthogonal or triclinic).
// Grid normalization (default): each atom's stamp and each bond's B are rescaled so that their
// grid quadrature sums exactly to m_a (resp. 1): sum_g rho_g dV = total mass and the box average
// of sigma_V equals the virial stress to round-off, for every kernel. `analytic` uses psi as is.
// Cost: O(atoms x points in the kernel support + bonds x points near the bond), via direct index
// ranges on the grid. Threads (as many as there is work for, ~2e5 stamp-box points each) own
// slabs of the grid's first index; atoms are binned by grid row so each thread visits only the
// atoms (bonds: all bonds) that can reach its slab, in one global order: every grid value is the
// same sum in the same order for any thread count.
// Orthogonal boxes with a radial or cell kernel take a row-wise path: the z range of each (i, j)
// row is computed from the sphere (cell: per-axis index sets), weights go to a dense buffer and
// are added to contiguous point-major accumulators (one or two cache lines per stamp).
// Explicit points use cell lists of atoms (bonds by their owner atom): cost O(points x atoms
// within the kernel reach), each point's sum in atom (bond) order as without cell lists.
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cg/core/units.hpp"
#include "cg/density/kernel.hpp"
#include "cg/io/trajectory.hpp"
#include "cg/potential/potential.hpp"

namespace cg::density {

struct Sampling {
  std::array<int, 3> shape{0, 0, 0};    // grid: points at fractional ((i+1/2)/n0, (j+1/2)/n1, (k+1/2)/n2)
  std::vector<Eigen::Vector3d> points;  // or explicit points [L] (used when shape is zero)
  bool is_grid() const { return shape[0] > 0; }
  std::size_t size() const {
    return is_grid() ? static_cast<std::size_t>(shape[0]) * shape[1] * shape[2] : points.size();
  }
  // Cartesian position of sample g in box b (grid points follow the box).
  Eigen::Vector3d position(std::size_t g, const Box& b) const;
};

enum class Normalization { grid, analytic };

// Raw per-point accumulators (one frame), channel order:
// m [M/L^3], n [1/L^3], p[3] = sum m v psi, mvv[6] = sum m v_i v_j psi (xx yy zz xy xz yz),
// e_pot [E/L^3], virial part W[6] = sum_pairs (g/r) d⊗d B [E/L^3].
// raw() returns them channel-major (raw[ch * size() + point]); accumulate() adds them point-major
// with only the channels the input needs (acc[point * nch + ch], nch = raw_channels(in)):
//   nch = 2  (m, n)            no velocities and no potential
//   nch = 12 (+ p, mvv, e_pot) velocities, no potential
//   nch = 18 (all)             with a potential
constexpr int kRaw = 18;

struct FieldDef {
  const char* name;
  int components;
  Dim dim;
};
// The derived fields in output order.
const std::vector<FieldDef>& field_defs();

struct FrameInput {
  const Box* box = nullptr;
  const std::vector<double>* x = nullptr;     // 3N positions [L] (any images)
  const std::vector<double>* v = nullptr;     // 3N velocities or null
  const std::vector<double>* mass = nullptr;  // N
  const std::vector<std::int32_t>* species = nullptr;
};

struct Counters {
  std::uint64_t atom_stamps = 0;  // atom-point kernel evaluations
  std::uint64_t bond_points = 0;  // bond-point B evaluations (each = quadrature points of psi)
};

class FieldComputer {
 public:
  FieldComputer(Kernel kernel, Sampling sampling, const potential::Potential* pot, const UnitSystem& units,
                Normalization norm = Normalization::grid, int threads = 0);
  // Raw accumulators [kRaw x size()] of one frame, channel-major.
  std::vector<double> raw(const FrameInput& in, Counters* counters = nullptr) const;
  // Same into a reused buffer (no reallocation between frames).
  void raw(const FrameInput& in, std::vector<double>& out, Counters* counters = nullptr) const;
  // Channels per point of accumulate() for this kind of input (2, 12 or 18).
  int raw_channels(const FrameInput& in) const;
  // Threads the atoms' stamping of such a frame uses (1 for a histogram of a small system).
  int atom_threads(const FrameInput& in) const;
  int threads() const { return threads_; }
  // acc += this frame's raw accumulators, point-major with raw_channels(in) channels per point
  // (acc is resized and zeroed when its size does not match). Not clearing acc between frames
  // sums the frames (the time average of the linear fields mass and number density).
  void accumulate(const FrameInput& in, std::vector<double>& acc, Counters* counters = nullptr) const;
  // Derived fields of point-major accumulators acc [size() x nch], only the fields with keep[d]
  // (field_defs() order), compactly: out[p * kept_components(keep) + c]; add: out += instead of =.
  void derive_selected(const std::vector<double>& acc, int nch, const std::vector<bool>& keep, std::vector<double>& out,
                       bool add) const;
  static int kept_components(const std::vector<bool>& keep);
  // Derived fields [size() x sum(components)] in field_defs() order from raw accumulators.
  std::vector<double> derive(const std::vector<double>& raw) const;
  void derive(const std::vector<double>& raw, std::vector<double>& out) const;
  // sum += derive(raw) without a temporary (time averages).
  void derive_add(const std::vector<double>& raw, std::vector<double>& sum) const;
  std::size_t size() const { return sampling_.size(); }
  static int total_components();
  const Kernel& kernel() const { return kernel_; }
  const Sampling& sampling() const { return sampling_; }

 private:
  // All write point-major accumulators with stride nch (atoms: channels 0..1 or 0..11; bonds 12..17).
  void stamp_atoms_grid(const FrameInput& in, const std::vector<double>& epot, std::vector<double>& acc, int nch,
                        Counters* c) const;
  void stamp_bonds_grid(const FrameInput& in, const std::vector<double>& d, const std::vector<std::size_t>& owner,
                        const std::vector<double>& coef, std::vector<double>& acc, int nch, Counters* c) const;
  void points_atoms(const FrameInput& in, const std::vector<double>& epot, std::vector<double>& acc, int nch,
                    Counters* c) const;
  void points_bonds(const FrameInput& in, const std::vector<double>& d, const std::vector<std::size_t>& owner,
                    const std::vector<double>& coef, std::vector<double>& acc, int nch, Counters* c) const;
  void derive_impl(const std::vector<double>& raw, std::vector<double>& f, bool add) const;
  void derive_point(const double r[kRaw], double o[29]) const;
  Kernel kernel_;
  Sampling sampling_;
  mutable std::vector<double> scratch_;  // point-major accumulators of raw()
  // Atoms binned by grid row for stamping, kept between frames (no reallocation).
  struct AtomBins {
    std::vector<Eigen::Vector3d> s, sf;  // wrapped fractional positions: in bin order, in atom order
    std::vector<std::size_t> atom;       // atom index of each binned entry
    std::vector<std::size_t> row;        // row[i]..row[i+1]: entries whose first-axis bin is i
    std::vector<std::size_t> start;      // counting-sort offsets
    std::vector<std::uint32_t> key;      // bin of each atom
  };
  mutable AtomBins bins_;
  const potential::Potential* pot_;
  UnitSystem units_;
  Normalization norm_;
  int threads_;
};

}  // namespace cg::density
