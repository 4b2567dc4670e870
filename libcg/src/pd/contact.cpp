#include "cg/pd/contact.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "cell_bins.hpp"
#include "kernels.hpp"

namespace cg::pd {

namespace {
// True when the pair (i, j) is in the bond list (rows hold partners > i in ascending order).
bool bonded_pair(const Bonds& b, std::size_t i, std::size_t j) {
  const std::size_t lo = std::min(i, j), hi = std::max(i, j);
  const auto* first = b.partner.data() + b.offsets[lo];
  const auto* last = b.partner.data() + b.offsets[lo + 1];
  return std::binary_search(first, last, static_cast<std::int32_t>(hi));
}
}  // namespace

void ContactList::build(const double* x, const double* x0, std::size_t n, const Periodicity& per, double cutoff,
                        double skin, const Bonds* bonded, double min_unbonded_r0) {
  skin_ = skin;
  ++builds_;
  xbuild_.assign(x, x + 3 * n);
  off_.assign(n + 1, 0);
  partner_.clear();
  std::array<double, 3> mlo{1e300, 1e300, 1e300}, mhi{-1e300, -1e300, -1e300};  // box of the searched nodes
  const std::size_t searched = select_searched(x, x0, n, bonded, 0.5 * (min_unbonded_r0 - cutoff - skin), mlo, mhi);
  if (searched == 0) return;
  const double rc = cutoff + skin;
  select_binned(x, n, per, searched < n, mlo, mhi, rc);
  const Grid g = set_up_cells(x, n, per, rc);
  bin_in_cell_order(g);
  pairs_.clear();
  for (std::size_t i = 0; i < n; ++i)
    if (mobile_[i]) search_node(g, i, per, rc * rc, bonded);
  assemble_rows(n);
}

std::size_t ContactList::select_searched(const double* x, const double* x0, std::size_t n, const Bonds* bonded,
                                         double lim, std::array<double, 3>& mlo, std::array<double, 3>& mhi) {
  // The nodes to search from (see contact.hpp): all of them unless the bond loop covers the
  // bonded pairs and the other pairs start far enough apart.
  mobile_.assign(n, 1);
  if (bonded == nullptr || !(lim > 0)) return n;
  std::size_t searched = 0;
  const double lim2 = lim * lim;
  for (std::size_t i = 0; i < n; ++i) {
    const double ux = x[3 * i] - x0[3 * i], uy = x[3 * i + 1] - x0[3 * i + 1], uz = x[3 * i + 2] - x0[3 * i + 2];
    mobile_[i] = ux * ux + uy * uy + uz * uz >= lim2 ? 1 : 0;
    searched += mobile_[i];
    if (mobile_[i])
      for (std::size_t d = 0; d < 3; ++d) {
        mlo[d] = std::min(mlo[d], x[3 * i + d]);
        mhi[d] = std::max(mhi[d], x[3 * i + d]);
      }
  }
  return searched;
}

void ContactList::select_binned(const double* x, std::size_t n, const Periodicity& per, bool some,
                                const std::array<double, 3>& mlo, const std::array<double, 3>& mhi, double rc) {
  // The nodes to bin: those that can be within rc of a searched node. Without periodic axes and
  // with a subset searched, the nodes inside the searched nodes' box grown by rc (a few hundred
  // around an impact instead of all); otherwise all nodes.
  cand_.clear();
  if (!per.any && some) {
    for (std::size_t i = 0; i < n; ++i) {
      bool in = true;
      for (std::size_t d = 0; d < 3; ++d) in = in && x[3 * i + d] >= mlo[d] - rc && x[3 * i + d] <= mhi[d] + rc;
      if (in) cand_.push_back(static_cast<std::int32_t>(i));
    }
  } else {
    cand_.resize(n);
    for (std::size_t i = 0; i < n; ++i) cand_[i] = static_cast<std::int32_t>(i);
  }
}

ContactList::Grid ContactList::set_up_cells(const double* x, std::size_t n, const Periodicity& per, double rc) {
  Grid g;
  const std::size_t nbin = cand_.size();
  std::array<double, 3> hi{};
  // Wrapped coordinates along periodic axes for binning (the positions themselves otherwise).
  if (per.any) {
    w_.assign(x, x + 3 * n);
    for (std::size_t d = 0; d < 3; ++d)
      if (per.p[d])
        for (std::size_t i = 0; i < n; ++i) w_[3 * i + d] -= per.len[d] * std::floor(w_[3 * i + d] / per.len[d]);
  }
  g.w = per.any ? w_.data() : x;
  for (std::size_t d = 0; d < 3; ++d) {
    if (per.p[d]) {
      g.lo[d] = 0;
      hi[d] = per.len[d];
    } else {
      g.lo[d] = 1e300;
      hi[d] = -1e300;
      for (const std::int32_t c : cand_) {
        const double v = g.w[3 * static_cast<std::size_t>(c) + d];
        g.lo[d] = std::min(g.lo[d], v);
        hi[d] = std::max(hi[d], v);
      }
    }
  }
  // Cell size >= rc; cap the number of cells at ~ 64 n (fragments flying apart spread the
  // bounding box; a lower cap enlarges the cells and multiplies the candidates to test).
  double scale = 1.0;
  for (;;) {
    double total = 1;
    for (std::size_t d = 0; d < 3; ++d) {
      const double L = std::max(hi[d] - g.lo[d], rc);
      g.nc[d] = std::max(1L, static_cast<long>(std::floor(L / (rc * scale))));
      if (!per.p[d]) g.nc[d] += 1;
      total *= static_cast<double>(g.nc[d]);
    }
    if (total <= std::min(64.0 * static_cast<double>(nbin) + 64, 6.7e7)) break;
    scale *= 1.5;
  }
  for (std::size_t d = 0; d < 3; ++d) {
    const double L = std::max(hi[d] - g.lo[d], rc);
    g.cs[d] = per.p[d] ? L / static_cast<double>(g.nc[d]) : std::max(rc * scale, L / static_cast<double>(g.nc[d]));
    if (per.p[d] && g.nc[d] < 3) g.nc[d] = 1, g.cs[d] = L;  // whole axis in one cell (no cell is visited twice)
  }
  return g;
}

void ContactList::bin_in_cell_order(const Grid& g) {
  // Counting sort of the binned nodes by cell (stable: ascending node index within a cell),
  // with their positions copied in cell order so that a cell's candidates are contiguous.
  const std::size_t nbin = cand_.size();
  const auto ncell = static_cast<std::size_t>(g.nc[0] * g.nc[1] * g.nc[2]);
  cell_.resize(nbin);
  head_.assign(ncell + 1, 0);
  for (std::size_t k = 0; k < nbin; ++k) {
    const auto i = static_cast<std::size_t>(cand_[k]);
    cell_[k] = static_cast<std::int32_t>((g.cell_of(i, 2) * g.nc[1] + g.cell_of(i, 1)) * g.nc[0] + g.cell_of(i, 0));
    head_[static_cast<std::size_t>(cell_[k]) + 1]++;
  }
  for (std::size_t c = 0; c < ncell; ++c) head_[c + 1] += head_[c];
  items_.resize(nbin);
  xs_.resize(3 * nbin);
  // head_[c] is used as the fill pointer, then restored.
  for (std::size_t k = 0; k < nbin; ++k) {
    const auto i = static_cast<std::size_t>(cand_[k]);
    const auto q = static_cast<std::size_t>(head_[static_cast<std::size_t>(cell_[k])]++);
    items_[q] = cand_[k];
    xs_[3 * q] = g.w[3 * i];
    xs_[3 * q + 1] = g.w[3 * i + 1];
    xs_[3 * q + 2] = g.w[3 * i + 2];
  }
  for (std::size_t c = ncell; c > 0; --c) head_[c] = head_[c - 1];
  head_[0] = 0;
}

void ContactList::search_node(const Grid& g, std::size_t i, const Periodicity& per, double rc2, const Bonds* bonded) {
  // Candidates j of the searched node i; a pair of two searched nodes is kept from its lower
  // node only, so each pair appears once.
  const double* w = g.w;
  const auto& nc = g.nc;
  const double xi = w[3 * i], yi = w[3 * i + 1], zi = w[3 * i + 2];
  std::array<long, 3> c{g.cell_of(i, 0), g.cell_of(i, 1), g.cell_of(i, 2)};
  std::array<long, 3> ca{}, cz{};
  for (std::size_t d = 0; d < 3; ++d) {
    ca[d] = c[d] - 1;
    cz[d] = c[d] + 1;
    if (nc[d] == 1)
      ca[d] = cz[d] = 0;
    else if (!per.p[d]) {
      ca[d] = std::max(ca[d], 0L);
      cz[d] = std::min(cz[d], nc[d] - 1);
    }
  }
  std::size_t cnt = 0;
  // Candidates of the items q0 .. q1-1 (cell order).
  auto scan = [&](std::size_t q0, std::size_t q1) {
    if (row_.size() < cnt + (q1 - q0)) row_.resize(2 * (cnt + (q1 - q0)) + 64);
    if (d2_.size() < q1 - q0) d2_.resize(2 * (q1 - q0) + 64);
    std::int32_t* __restrict out = row_.data();
    double* __restrict dd = d2_.data();
    const std::size_t m = q1 - q0;
    // Distances first (contiguous positions: vectorizes), then a branch-free compaction
    // (the test is unpredictable): write always, advance on a hit.
    squared_distances(xi, yi, zi, xs_.data() + 3 * q0, m, per, dd);
    const std::int32_t* __restrict it = items_.data() + q0;
    for (std::size_t q = 0; q < m; ++q) {
      out[cnt] = it[q];
      cnt += static_cast<std::size_t>((dd[q] < rc2) & (static_cast<std::size_t>(it[q]) != i));
    }
  };
  // Wrap (periodic axes only reach -1 and nc): no integer division per cell.
  auto wrap = [](long k, long m) { return k < 0 ? k + m : k >= m ? k - m : k; };
  const bool xrun = ca[0] >= 0 && cz[0] < nc[0];  // the x-neighbour cells are consecutive
  for (long kz = ca[2]; kz <= cz[2]; ++kz)
    for (long ky = ca[1]; ky <= cz[1]; ++ky) {
      const auto base = static_cast<std::size_t>((wrap(kz, nc[2]) * nc[1] + wrap(ky, nc[1])) * nc[0]);
      if (xrun) {
        // Consecutive cells hold consecutive items: one contiguous range per (y, z) row.
        scan(static_cast<std::size_t>(head_[base + static_cast<std::size_t>(ca[0])]),
             static_cast<std::size_t>(head_[base + static_cast<std::size_t>(cz[0]) + 1]));
      } else {
        for (long kx = ca[0]; kx <= cz[0]; ++kx) {
          const std::size_t cc = base + static_cast<std::size_t>(wrap(kx, nc[0]));
          scan(static_cast<std::size_t>(head_[cc]), static_cast<std::size_t>(head_[cc + 1]));
        }
      }
    }
  for (std::size_t q = 0; q < cnt; ++q) {
    const auto j = static_cast<std::size_t>(row_[q]);
    if (mobile_[j] && j < i) continue;                              // found from j
    if (bonded != nullptr && bonded_pair(*bonded, i, j)) continue;  // the bond loop's
    pairs_.emplace_back(static_cast<std::int32_t>(i), static_cast<std::int32_t>(j));
  }
}

void ContactList::assemble_rows(std::size_t n) {
  // Full rows (each node gathers over its own), ascending partners.
  for (const auto& [i, j] : pairs_) {
    off_[static_cast<std::size_t>(i) + 1]++;
    off_[static_cast<std::size_t>(j) + 1]++;
  }
  for (std::size_t i = 0; i < n; ++i) off_[i + 1] += off_[i];
  partner_.resize(static_cast<std::size_t>(off_[n]));
  std::vector<std::int64_t>& fill = fill_;
  fill.assign(off_.begin(), off_.end() - 1);
  for (const auto& [i, j] : pairs_) {
    partner_[static_cast<std::size_t>(fill[static_cast<std::size_t>(i)]++)] = j;
    partner_[static_cast<std::size_t>(fill[static_cast<std::size_t>(j)]++)] = i;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (off_[i + 1] - off_[i] > 1) std::sort(partner_.begin() + off_[i], partner_.begin() + off_[i + 1]);
}

bool ContactList::stale(const double* x, std::size_t n) const {
  if (xbuild_.size() != 3 * n) return true;
  const double lim = 0.25 * skin_ * skin_;
  int bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[3 * i] - xbuild_[3 * i], dy = x[3 * i + 1] - xbuild_[3 * i + 1],
                 dz = x[3 * i + 2] - xbuild_[3 * i + 2];
    bad |= dx * dx + dy * dy + dz * dz > lim ? 1 : 0;
  }
  return bad != 0;
}

namespace kernels {
std::size_t contact_row_sum(std::size_t i, const std::int32_t* row, std::size_t L, const double* flag,
                            const ContactParams& p, const double* x, const double* x0, const double* vol,
                            const Periodicity& per, double* f, double* energy) {
  const double dmax = peri::kContactReach * p.lc;
  double fx = 0, fy = 0, fz = 0, e = 0;
  std::size_t hits = 0;
  for (std::size_t q = 0; q < L; ++q) {
    if (flag[q] == 0.0) continue;
    const auto j = static_cast<std::size_t>(row[q]);
    double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1], dz = x[3 * i + 2] - x[3 * j + 2];
    double ax = x0[3 * i] - x0[3 * j], ay = x0[3 * i + 1] - x0[3 * j + 1], az = x0[3 * i + 2] - x0[3 * j + 2];
    if (per.any) {
      per.apply(dx, dy, dz);
      per.apply(ax, ay, az);
    }
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double d = std::min(peri::kContactFraction * std::sqrt(ax * ax + ay * ay + az * az), dmax);
    if (!(r < d) || !(r > 0.0)) continue;
    ++hits;
    const double dr = r - d;
    const double rk = (15.0 * p.c * vol[j]) * (dr / p.delta);
    const double fp = -(rk / r);
    fx += dx * fp;
    fy += dy * fp;
    fz += dz * fp;
    e += 0.5 * 0.5 * rk * dr;
  }
  f[3 * i] += fx;
  f[3 * i + 1] += fy;
  f[3 * i + 2] += fz;
  if (energy) energy[i] += e;
  return hits;
}

std::size_t contact_bond_row(std::size_t i, const std::int32_t* row, const double* r0v, std::size_t L,
                             const ContactParams& p, const double* x, const double* vol, const Periodicity& per,
                             double* F, double* E, std::size_t lo) {
  const double dmax = peri::kContactReach * p.lc;
  const std::size_t ii = i - lo;
  std::size_t hits = 0;
  double fx = 0, fy = 0, fz = 0, e = 0;
  for (std::size_t q = 0; q < L; ++q) {
    if (q > 0 && row[q] == row[q - 1]) continue;  // one pair, several bonds: one contact
    const auto j = static_cast<std::size_t>(row[q]);
    double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1], dz = x[3 * i + 2] - x[3 * j + 2];
    if (per.any) per.apply(dx, dy, dz);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double d = std::min(peri::kContactFraction * std::fabs(r0v[q]), dmax);
    if (!(r < d) || !(r > 0.0)) continue;
    ++hits;
    const double dr = r - d;
    const double rki = (15.0 * p.c * vol[j]) * (dr / p.delta), rkj = (15.0 * p.c * vol[i]) * (dr / p.delta);
    const double fpi = -(rki / r), fpj = -(rkj / r);
    fx += dx * fpi;
    fy += dy * fpi;
    fz += dz * fpi;
    const std::size_t jj = j - lo;
    F[4 * jj] -= dx * fpj;
    F[4 * jj + 1] -= dy * fpj;
    F[4 * jj + 2] -= dz * fpj;
    if (E) {
      e += 0.5 * 0.5 * rki * dr;
      E[jj] += 0.5 * 0.5 * rkj * dr;
    }
  }
  F[4 * ii] += fx;
  F[4 * ii + 1] += fy;
  F[4 * ii + 2] += fz;
  if (E) E[ii] += e;
  return hits;
}
}  // namespace kernels

std::size_t contact_forces(const ContactList& list, const ContactParams& p, const double* x, const double* x0,
                           const double* vol, std::size_t n, const Periodicity& per, double* f, double* energy) {
  return kernels::best().contact(list.offsets().data(), list.partners().data(), p, x, x0, vol, n, per, f, energy);
}

}  // namespace cg::pd
