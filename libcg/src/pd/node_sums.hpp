#pragma once
// Private to libcg/pd: per-node sums over the stored bonds (each bond adds a term to each end),
// computed in parallel with the bits of the serial loop
//   for i ascending: for the bonds q of row i in storage order: S_i += a_q; S_j += b_q,
// in which node m receives, in this order, the terms of the rows i < m that reach it (rows
// ascending) and then those of its own row.
//
// Thread t owns the nodes [lo_t, lo_{t+1}) (split by bond count) and visits, in row order, the
// bonds of the rows before lo_t that reach its nodes (a row's partners ascend: from the first
// partner >= lo_t, found by binary search, to the last below lo_{t+1}), then its own rows whole,
// adding only into its own nodes. Each node's terms are added by one thread in the serial order:
// the sums are bitwise the serial ones for any thread count. The work of thread t is its rows'
// bonds, the bonds reaching its nodes from earlier rows, and one binary search per earlier row.
#include <algorithm>
#include <cstdint>
#include <vector>

#include <omp.h>

#include "cg/pd/bonds.hpp"

namespace cg::pd {

// Calls visit(i, j, q, own_i, own_j) for the bonds q = (i, j) of b: visit adds bond q's term of
// node i when own_i and of node j when own_j, and nothing else (no other shared writes).
template <class Visit>
void for_node_sums(const Bonds& b, Visit&& visit) {
  const std::size_t n = b.nodes();
  const std::int64_t* off = b.offsets.data();
  const std::int32_t* partner = b.partner.data();
  const auto T = static_cast<std::size_t>(n >= kOmpMinNodes ? std::max(1, omp_get_max_threads()) : 1);
  std::vector<std::size_t> lo{0};
  for (std::size_t t = 1; t < T; ++t) {  // the first row at or past bond nb t / T
    const auto target = static_cast<std::int64_t>(b.size() * t / T);
    lo.push_back(std::max(lo.back(), static_cast<std::size_t>(std::lower_bound(off, off + n, target) - off)));
  }
  lo.push_back(n);
#pragma omp parallel for num_threads(static_cast <int>(T)) schedule(static, 1) if (T > 1)
  for (std::size_t t = 0; t < T; ++t) {
    const std::size_t a = lo[t], z = lo[t + 1];
    if (a == z) continue;
    const auto first = static_cast<std::int32_t>(a), end = static_cast<std::int32_t>(z);
    for (std::size_t i = 0; i < a; ++i) {
      const std::int32_t* e = partner + off[i + 1];
      for (const std::int32_t* p = std::lower_bound(partner + off[i], e, first); p < e && *p < end; ++p)
        visit(i, static_cast<std::size_t>(*p), static_cast<std::size_t>(p - partner), false, true);
    }
    for (std::size_t i = a; i < z; ++i)
      for (auto q = static_cast<std::size_t>(off[i]); q < static_cast<std::size_t>(off[i + 1]); ++q) {
        const auto j = static_cast<std::size_t>(partner[q]);
        visit(i, j, q, true, j < z);
      }
  }
}

}  // namespace cg::pd
