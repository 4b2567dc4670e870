#pragma once
// Short-range contact between nodes (any pair, bonded or not, as LAMMPS PERI): with
// d_ij = min(0.9 |x0_i - x0_j|, 1.35 lc), a pair closer than d_ij repels with force density on i
//   f_i = -(15 c V_j (r - d_ij) / delta) (x_i - x_j) / r,   energy 1/2 * 15 c V_i V_j (r - d_ij)^2 / delta
// (c the model's micromodulus 18K/(pi delta^4), delta the horizon).
// Pairs in the bond list (intact or broken) are handled by the models' bond loops, which already
// have their distance (Model::bond_loop_contact). The ContactList holds the other candidates:
// found with a cell list over the current positions and a Verlet skin (never from the horizon
// list), each node's candidates sorted by index so the force sum does not depend on when the
// list was built (a candidate out of contact adds nothing); each node gathers over its own row.
// Only pairs with a node that may have moved far enough are searched: a pair outside the bond
// list has |x0_i - x0_j| >= R (R = delta when the bonds are all pairs within the horizon), so it
// can only touch (r < 1.35 lc) once |u_i| + |u_j| > R - 1.35 lc (u = x - x0): the nodes with
// |u| < (R - 1.35 lc - skin)/2 at a build cannot, until the next build, touch each other. On
// non-periodic bodies only the nodes within 1.35 lc + skin of the searched nodes' bounding box
// are binned.
// The search runs on one thread (its cost is proportional to the nodes searched, usually few;
// bodies from a body.h5, whose bonds need not be all pairs within the horizon, search all nodes).
// Memory: 4 B per candidate + 8 B per node of offsets + 24 B per node of reference positions
// for the skin test; the cell-list scratch (reused between builds) adds about 40 B per node.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "cg/pd/bonds.hpp"

namespace cg::pd {

class ContactList {
 public:
  // cutoff = 1.35 lc; skin extra (length). bonded: the pairs to leave out (the bond loop's), or
  // null for all pairs; min_unbonded_r0: a lower bound of |x0_i - x0_j| over the pairs not in
  // `bonded` (0 when unknown: every node is searched).
  void build(const double* x, const double* x0, std::size_t n, const Periodicity& per, double cutoff, double skin,
             const Bonds* bonded, double min_unbonded_r0);
  // True when some node moved more than skin/2 since the last build.
  bool stale(const double* x, std::size_t n) const;
  // For a caller's own loop over the nodes: the positions at the last build (null before the
  // first) and the squared displacement beyond which the list is stale, (skin/2)^2.
  const double* xbuild(std::size_t n) const { return xbuild_.size() == 3 * n ? xbuild_.data() : nullptr; }
  double stale_distance2() const { return 0.25 * skin_ * skin_; }
  std::size_t pairs() const { return partner_.size(); }
  const std::vector<std::int64_t>& offsets() const { return off_; }
  const std::vector<std::int32_t>& partners() const { return partner_; }
  std::size_t builds() const { return builds_; }

 private:
  // The cell grid of one build: cells of at least rc over the binned nodes' positions w
  // (wrapped along periodic axes).
  struct Grid {
    std::array<double, 3> lo{}, cs{};
    std::array<long, 3> nc{};
    const double* w = nullptr;
    long cell_of(std::size_t i, std::size_t d) const {
      const long c = static_cast<long>(std::floor((w[3 * i + d] - lo[d]) / cs[d]));
      return std::clamp(c, 0L, nc[d] - 1);
    }
  };
  // The steps of build(): the nodes to search from (mobile_; returns their count, their box in
  // mlo/mhi), the nodes to bin (cand_), the cells, the binned nodes in cell order (head_,
  // items_, xs_), one searched node's pairs (pairs_), the rows (off_, partner_).
  std::size_t select_searched(const double* x, const double* x0, std::size_t n, const Bonds* bonded, double lim,
                              std::array<double, 3>& mlo, std::array<double, 3>& mhi);
  void select_binned(const double* x, std::size_t n, const Periodicity& per, bool some,
                     const std::array<double, 3>& mlo, const std::array<double, 3>& mhi, double rc);
  Grid set_up_cells(const double* x, std::size_t n, const Periodicity& per, double rc);
  void bin_in_cell_order(const Grid& g);
  void search_node(const Grid& g, std::size_t i, const Periodicity& per, double rc2, const Bonds* bonded);
  void assemble_rows(std::size_t n);
  std::vector<std::int64_t> off_;
  std::vector<std::int32_t> partner_;
  std::vector<double> xbuild_;
  // Scratch reused between builds (no allocation once sized).
  std::vector<double> w_;                                     // 3N wrapped positions
  std::vector<double> xs_;                                    // 3N wrapped positions in cell order
  std::vector<std::int32_t> cand_;                            // the nodes binned (all, or those near searched ones)
  std::vector<std::int32_t> cell_, items_;                    // cell of each binned node; binned nodes in cell order
  std::vector<std::int64_t> head_;                            // ncell + 1
  std::vector<std::uint8_t> mobile_;                          // N: searched at this build
  std::vector<std::int32_t> row_;                             // candidates of one node
  std::vector<double> d2_;                                    // squared distances of one cell range
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs_;  // (i, j) found, each pair once
  std::vector<std::int64_t> fill_;                            // N row fill pointers
  double skin_ = 0;
  std::size_t builds_ = 0;
};

struct ContactParams {
  double c = 0;      // micromodulus (force/length^6)
  double delta = 0;  // horizon
  double lc = 0;     // lattice spacing
};

// Adds contact force densities to f; adds energy densities to energy when non-null. Returns the
// number of the list's pairs in contact.
std::size_t contact_forces(const ContactList& list, const ContactParams& p, const double* x, const double* x0,
                           const double* vol, std::size_t n, const Periodicity& per, double* f, double* energy);

}  // namespace cg::pd
