#pragma once
// Short-range contact between nodes (any pair, bonded or not, as LAMMPS PERI): with
// d_ij = min(0.9 |x0_i - x0_j|, 1.35 lc), a pair closer than d_ij repels with force density on i
//   f_i = -(15 c V_j (r - d_ij) / delta) (x_i - x_j) / r,   energy 1/2 * 15 c V_i V_j (r - d_ij)^2 / delta
// (c the model's micromodulus 18K/(pi delta^4), delta the horizon). Candidates come from a cell
// list over the current positions with a Verlet skin (not from the horizon list); each node's
// candidates are sorted by index so the force sum does not depend on when the list was built
// (a candidate out of contact adds nothing). Each node gathers over its own row (race-free).
// Memory: 4 B per candidate (about 26 per node on a simple-cubic lattice with the default skin)
// + 8 B per node of offsets + 24 B per node of reference positions for the skin test; the
// cell-list scratch (reused between builds) adds about 40 B per node.
#include <cstdint>
#include <vector>

#include "cg/pd/bonds.hpp"

namespace cg::pd {

class ContactList {
 public:
  // cutoff = 1.35 lc; skin extra (length).
  void build(const double* x, std::size_t n, const Periodicity& per, double cutoff, double skin);
  // True when some node moved more than skin/2 since the last build.
  bool stale(const double* x, std::size_t n) const;
  std::size_t pairs() const { return partner_.size(); }
  const std::vector<std::int64_t>& offsets() const { return off_; }
  const std::vector<std::int32_t>& partners() const { return partner_; }
  std::size_t builds() const { return builds_; }

 private:
  std::vector<std::int64_t> off_;
  std::vector<std::int32_t> partner_;
  std::vector<double> xbuild_;
  // Scratch reused between builds (no allocation once sized).
  std::vector<double> w_;                  // 3N wrapped positions
  std::vector<double> xs_;                 // 3N wrapped positions in cell order
  std::vector<std::int32_t> cell_, items_;  // N cell of each node; nodes in cell order
  std::vector<std::int64_t> head_;         // ncell + 1
  std::vector<std::vector<std::int32_t>> tbuf_;  // per thread: rows of its nodes
  std::vector<std::vector<std::int32_t>> trow_;  // per thread: one row being built
  std::vector<std::vector<double>> td2_;         // per thread: squared distances of one cell
  double skin_ = 0;
  std::size_t builds_ = 0;
};

struct ContactParams {
  double c = 0;      // micromodulus (force/length^6)
  double delta = 0;  // horizon
  double lc = 0;     // lattice spacing
};

// Adds contact force densities to f; adds energy densities to energy when non-null.
void contact_forces(const ContactList& list, const ContactParams& p, const double* x, const double* x0,
                    const double* vol, std::size_t n, const Periodicity& per, double* f, double* energy);

}  // namespace cg::pd
