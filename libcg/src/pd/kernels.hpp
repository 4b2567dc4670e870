#pragma once
// Private to libcg/pd: the hot bond loops, compiled three times (generic x86-64, AVX2+FMA and
// AVX-512, see kernels_generic.cpp / kernels_avx2.cpp / kernels_avx512.cpp) and chosen at run
// time by the CPU's features.
//
// Thread scheme (bonds stored once, forces to both ends, see cg/pd/bonds.hpp): thread t owns the
// rows [lo_t, lo_{t+1}) (balanced by the row cost model below) and so the bonds in them (their broken flags
// are written by that thread only). It accumulates forces, stretch minima and energies into a
// private window buffer covering the nodes it can touch, [lo_t, hi_t) with hi_t = 1 + the
// largest partner in its rows (nodes are sorted along a space-filling curve, so windows are
// short). The windows are then summed node by node in thread order: no data races, no atomics,
// and bitwise reproducible for a fixed thread count.
// Buffers grow and are reused: no per-step allocation.
#include <algorithm>
#include <cstdint>
#include <type_traits>
#include <vector>

#include "cg/pd/contact.hpp"
#include "cg/pd/model.hpp"
#include "laws/lps.hpp"
#include "laws/pmb.hpp"
#include "laws/pmb_bond.hpp"
#include "laws/table.hpp"
#include "laws/tensor.hpp"

namespace cg::pd::kernels {

struct Scratch {
  int threads = 0;
  std::size_t n = 0, nb = 0, max_row = 0;
  std::vector<std::size_t> lo, hi;           // T+1 row starts; T window ends
  std::vector<std::vector<double>> F, S, E;  // per thread: 4 w (force, stretch minimum), w (LPS), w (w = hi - lo)
  std::vector<double> node_a, node_b;        // per node (LPS: theta/m and 1/m)
  std::vector<double> tmin;                  // per thread: minimum of s0_new over its nodes
  // Cost of a row of L bonds in units of a tenth of a bond of the vectorized pass: a fixed part
  // per row (call, set-up, reductions) and the bonds of the scalar remainder (L mod 8 on
  // AVX-512) at about twice a vector bond. Fitted to per-row cycle counts of the projectile
  // benchmark (83 + 7.3 L + 15.5 (L mod 8) cycles); splitting by bond count alone left the rows
  // of the short-row end of the space-filling curve 8% slower. A row with periodic partners
  // (Bonds::row_shifted) costs 0.7 of a bond more per bond: its wrap-around partners' positions
  // and window entries are a box away, out of the caches, and such rows gather at the low end of
  // the curve (a bond is stored by its lower node), so without the term the first thread of the
  // periodic 60^3 block spent 10% longer in its rows than the second (measured per thread; 7 is
  // the balance point of that block and of a 100 x 100 x 60 one). A function of the bonds only,
  // so the split (and the bits of the result) depends on the thread count alone.
  static std::int64_t row_cost(std::int64_t L, bool shifted) {
    return L == 0 ? 0 : 10 * (11 + L + 2 * (L % 8)) + (shifted ? 7 * L : 0);
  }
  static std::int64_t row_cost(const Bonds& b, std::size_t i) {
    return row_cost(b.offsets[i + 1] - b.offsets[i], !b.row_shifted.empty() && b.row_shifted[i] != 0);
  }
  // (Re)plans the row split for T threads when the bonds or the thread count changed.
  void plan(const Bonds& b, std::size_t nodes, int T) {
    if (threads == T && n == nodes && nb == b.size() && lo.size() == static_cast<std::size_t>(T) + 1) return;
    threads = T;
    n = nodes;
    nb = b.size();
    max_row = 0;
    for (std::size_t i = 0; i < nodes; ++i)
      max_row = std::max(max_row, static_cast<std::size_t>(b.offsets[i + 1] - b.offsets[i]));
    lo.assign(static_cast<std::size_t>(T) + 1, nodes);
    hi.assign(static_cast<std::size_t>(T), 0);
    lo[0] = 0;
    std::int64_t total = 0;
    for (std::size_t i = 0; i < nodes; ++i) total += row_cost(b, i);
    std::size_t row = 0;
    std::int64_t done = 0;
    for (int t = 1; t < T; ++t) {
      const std::int64_t target = total * t / T;
      while (row < nodes && done < target) {
        done += row_cost(b, row);
        ++row;
      }
      lo[static_cast<std::size_t>(t)] = row;
    }
    for (int t = 0; t < T; ++t) {
      const auto a = lo[static_cast<std::size_t>(t)], z = lo[static_cast<std::size_t>(t) + 1];
      std::size_t h = z;
      for (std::size_t i = a; i < z; ++i)
        if (b.offsets[i + 1] > b.offsets[i])
          h = std::max(h, static_cast<std::size_t>(b.partner[static_cast<std::size_t>(b.offsets[i + 1] - 1)]) + 1);
      hi[static_cast<std::size_t>(t)] = std::max(h, a);
    }
    F.resize(static_cast<std::size_t>(T));
    tmin.assign(static_cast<std::size_t>(T), 0.0);
    S.resize(static_cast<std::size_t>(T));
    E.resize(static_cast<std::size_t>(T));
    for (int t = 0; t < T; ++t) {
      const std::size_t w = hi[static_cast<std::size_t>(t)] - lo[static_cast<std::size_t>(t)];
      F[static_cast<std::size_t>(t)].resize(4 * w);
      S[static_cast<std::size_t>(t)].resize(w);
    }
  }
  void want_energy() {
    for (std::size_t t = 0; t < E.size(); ++t) E[t].resize(hi[t] - lo[t]);
  }
};

struct Table {
  void (*pmb)(double c, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&, Scratch&);
  void (*pmb_per_bond)(const double* c, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&,
                       Scratch&);
  void (*table)(const TableData&, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&, Scratch&);
  void (*lps)(const LpsData&, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&, Scratch&);
  void (*tensor)(const TensorData&, const Failure&, Bonds&, const ForceInput&, ForceOutput&, Scratch&);
  // Contact forces (cg/pd/contact.hpp) over a full candidate list (each node gathers its row).
  std::size_t (*contact)(const std::int64_t* off, const std::int32_t* partner, const ContactParams&, const double* x,
                         const double* x0, const double* vol, std::size_t n, const Periodicity&, double* f,
                         double* energy);
  const char* isa;
};

// Contact force (and energy when non-null) on node i from the candidates with flag[q] != 0,
// evaluated and summed in candidate order (contact.cpp, no reassociation); returns how many
// candidates are in contact.
std::size_t contact_row_sum(std::size_t i, const std::int32_t* row, std::size_t L, const double* flag,
                            const ContactParams& p, const double* x, const double* x0, const double* vol,
                            const Periodicity& per, double* f, double* energy);

// Contact forces of the pairs of one bond row (node i, partners row[0..L), reference lengths
// |r0v[q]|): for each pair in contact (r < min(0.9 r0, 1.35 lc)) adds its force and energy
// densities to both ends in window coordinates (F[4 (k - lo) + 0..2], E[k - lo]; E may be null);
// a pair listed twice (several bonds) counts once. Returns the number of pairs in contact.
std::size_t contact_bond_row(std::size_t i, const std::int32_t* row, const double* r0v, std::size_t L,
                             const ContactParams& p, const double* x, const double* vol, const Periodicity& per,
                             double* F, double* E, std::size_t lo);

const Table& generic();
const Table& avx2();    // only call when the CPU has AVX2 and FMA
const Table& avx512();  // only call when the CPU has AVX-512 F/DQ/VL
// The best table for this CPU (CG_PD_ISA=generic|avx2 in the environment forces that one).
const Table& best();

}  // namespace cg::pd::kernels
