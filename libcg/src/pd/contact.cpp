#include "cg/pd/contact.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "cell_bins.hpp"

namespace cg::pd {

void ContactList::build(const double* x, std::size_t n, const Periodicity& per, double cutoff, double skin) {
  skin_ = skin;
  ++builds_;
  xbuild_.assign(x, x + 3 * n);
  const double rc = cutoff + skin;
  std::array<double, 3> lo{}, hi{};
  std::array<long, 3> nc{};
  std::array<double, 3> cs{};
  // Wrapped coordinates along periodic axes for binning.
  std::vector<double> w(x, x + 3 * n);
  for (std::size_t d = 0; d < 3; ++d) {
    if (per.p[d]) {
      for (std::size_t i = 0; i < n; ++i) w[3 * i + d] -= per.len[d] * std::floor(w[3 * i + d] / per.len[d]);
      lo[d] = 0;
      hi[d] = per.len[d];
    } else {
      lo[d] = 1e300;
      hi[d] = -1e300;
      for (std::size_t i = 0; i < n; ++i) { lo[d] = std::min(lo[d], w[3 * i + d]); hi[d] = std::max(hi[d], w[3 * i + d]); }
    }
  }
  // Cell size >= rc; cap the number of cells at ~ 8 n (fragments flying apart).
  double scale = 1.0;
  for (;;) {
    double total = 1;
    for (std::size_t d = 0; d < 3; ++d) {
      const double L = std::max(hi[d] - lo[d], rc);
      nc[d] = std::max(1L, static_cast<long>(std::floor(L / (rc * scale))));
      if (!per.p[d]) nc[d] += 1;
      total *= static_cast<double>(nc[d]);
    }
    if (total <= 8.0 * static_cast<double>(n) + 64) break;
    scale *= 1.5;
  }
  for (std::size_t d = 0; d < 3; ++d) {
    const double L = std::max(hi[d] - lo[d], rc);
    cs[d] = per.p[d] ? L / static_cast<double>(nc[d]) : std::max(rc * scale, L / static_cast<double>(nc[d]));
    if (per.p[d] && nc[d] < 3) nc[d] = 1, cs[d] = L;  // whole axis in one cell
  }
  auto cell_of = [&](std::size_t i, std::size_t d) {
    const long c = static_cast<long>(std::floor((w[3 * i + d] - lo[d]) / cs[d]));
    return std::clamp(c, 0L, nc[d] - 1);
  };
  const auto ncell = static_cast<std::size_t>(nc[0] * nc[1] * nc[2]);
  const CellBins bins = bin_nodes(n, ncell, [&](std::size_t i) {
    return static_cast<std::size_t>((cell_of(i, 2) * nc[1] + cell_of(i, 1)) * nc[0] + cell_of(i, 0));
  });
  const auto& head = bins.head;
  const auto& items = bins.items;
  const double rc2 = rc * rc;
  // Visits the candidates of node i (cells may repeat on short periodic axes: rows are deduplicated).
  auto visit = [&](std::size_t i, auto&& emit) {
    std::array<long, 3> c{cell_of(i, 0), cell_of(i, 1), cell_of(i, 2)};
    std::array<long, 3> a{}, z{};
    for (std::size_t d = 0; d < 3; ++d) {
      a[d] = c[d] - 1;
      z[d] = c[d] + 1;
      if (nc[d] == 1) a[d] = z[d] = 0;
      else if (!per.p[d]) { a[d] = std::max(a[d], 0L); z[d] = std::min(z[d], nc[d] - 1); }
    }
    for (long kz = a[2]; kz <= z[2]; ++kz)
      for (long ky = a[1]; ky <= z[1]; ++ky)
        for (long kx = a[0]; kx <= z[0]; ++kx) {
          const long wx = (kx + nc[0]) % nc[0], wy = (ky + nc[1]) % nc[1], wz = (kz + nc[2]) % nc[2];
          const auto cc = static_cast<std::size_t>((wz * nc[1] + wy) * nc[0] + wx);
          for (std::size_t q = head[cc]; q < head[cc + 1]; ++q) {
            const std::size_t j = items[q];
            if (j == i) continue;
            double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1], dz = x[3 * i + 2] - x[3 * j + 2];
            if (per.any) per.apply(dx, dy, dz);
            if (dx * dx + dy * dy + dz * dz < rc2) emit(j);
          }
        }
  };
  // Pass 1: counts; pass 2: fill, sort and deduplicate each row in place; then compact.
  off_.assign(n + 1, 0);
#pragma omp parallel for schedule(dynamic, 512) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    std::int64_t c = 0;
    visit(i, [&](std::size_t) { ++c; });
    off_[i + 1] = c;
  }
  for (std::size_t i = 0; i < n; ++i) off_[i + 1] += off_[i];
  partner_.resize(static_cast<std::size_t>(off_[n]));
  count_.assign(n, 0);
#pragma omp parallel for schedule(dynamic, 512) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t* row = partner_.data() + off_[i];
    std::int64_t c = 0;
    visit(i, [&](std::size_t j) { row[c++] = static_cast<std::int32_t>(j); });
    std::sort(row, row + c);
    count_[i] = static_cast<std::int64_t>(std::unique(row, row + c) - row);
  }
  std::int64_t wpos = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t start = off_[i];
    off_[i] = wpos;
    for (std::int64_t k = 0; k < count_[i]; ++k) partner_[static_cast<std::size_t>(wpos++)] = partner_[static_cast<std::size_t>(start + k)];
  }
  off_[n] = wpos;
  partner_.resize(static_cast<std::size_t>(wpos));
}

bool ContactList::stale(const double* x, std::size_t n) const {
  if (xbuild_.size() != 3 * n) return true;
  const double lim = 0.25 * skin_ * skin_;
  int bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[3 * i] - xbuild_[3 * i], dy = x[3 * i + 1] - xbuild_[3 * i + 1], dz = x[3 * i + 2] - xbuild_[3 * i + 2];
    if (dx * dx + dy * dy + dz * dz > lim) bad |= 1;
  }
  return bad != 0;
}

void contact_forces(const ContactList& list, const ContactParams& p, const double* x, const double* x0,
                    const double* vol, std::size_t n, const Periodicity& per, double* f, double* energy) {
  const auto& off = list.offsets();
  const auto& pa = list.partners();
  const double dmax = 1.35 * p.lc;
  const auto nn = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
  for (std::int64_t ii = 0; ii < nn; ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    double fx = 0, fy = 0, fz = 0, e = 0;
    for (auto k = static_cast<std::size_t>(off[i]); k < static_cast<std::size_t>(off[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(pa[k]);
      double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1], dz = x[3 * i + 2] - x[3 * j + 2];
      if (per.any) per.apply(dx, dy, dz);
      const double rsq = dx * dx + dy * dy + dz * dz;
      if (rsq >= dmax * dmax) continue;
      double ax = x0[3 * i] - x0[3 * j], ay = x0[3 * i + 1] - x0[3 * j + 1], az = x0[3 * i + 2] - x0[3 * j + 2];
      if (per.any) per.apply(ax, ay, az);
      const double rsq0 = ax * ax + ay * ay + az * az;
      const double r = std::sqrt(rsq);
      const double d = std::min(0.9 * std::sqrt(rsq0), dmax);
      if (r < d) {
        const double dr = r - d;
        const double rk = (15.0 * p.c * vol[j]) * (dr / p.delta);
        const double fp = r > 0.0 ? -(rk / r) : 0.0;
        fx += dx * fp; fy += dy * fp; fz += dz * fp;
        if (energy) e += 0.5 * 0.5 * rk * dr;
      }
    }
    f[3 * i] += fx; f[3 * i + 1] += fy; f[3 * i + 2] += fz;
    if (energy) energy[i] += e;
  }
}

}  // namespace cg::pd
