#pragma once
// Cell-list helpers of the bond and contact searches. Nodes binned into cells by a stable
// counting sort: the nodes of cell c are
// items[head[c]], ..., items[head[c+1] - 1], in ascending node order. O(nodes + cells).
#include <cstddef>
#include <vector>

#include "cg/pd/bonds.hpp"

namespace cg::pd {

struct CellBins {
  std::vector<std::size_t> head;   // ncell + 1 offsets
  std::vector<std::size_t> items;  // node indices grouped by cell
};

// cell_of(i) gives the linear cell index (< ncell) of node i.
template <class CellOf>
CellBins bin_nodes(std::size_t n, std::size_t ncell, CellOf&& cell_of) {
  CellBins b{std::vector<std::size_t>(ncell + 1, 0), std::vector<std::size_t>(n)};
  std::vector<std::size_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = cell_of(i);
    b.head[cell[i] + 1]++;
  }
  for (std::size_t c = 0; c < ncell; ++c) b.head[c + 1] += b.head[c];
  std::vector<std::size_t> fill(b.head.begin(), b.head.end() - 1);
  for (std::size_t i = 0; i < n; ++i) b.items[fill[cell[i]]++] = i;
  return b;
}

// Squared distances from (xi, yi, zi) to the m positions p[3q..3q+2] (minimum image on the
// periodic axes), into r2[0 .. m-1]. Contiguous positions: the loop vectorizes.
inline void squared_distances(double xi, double yi, double zi, const double* __restrict p, std::size_t m,
                              const Periodicity& per, double* __restrict r2) {
  if (per.any) {
    for (std::size_t q = 0; q < m; ++q) {
      double dx = xi - p[3 * q], dy = yi - p[3 * q + 1], dz = zi - p[3 * q + 2];
      per.apply(dx, dy, dz);
      r2[q] = dx * dx + dy * dy + dz * dz;
    }
  } else {
    for (std::size_t q = 0; q < m; ++q) {
      const double dx = xi - p[3 * q], dy = yi - p[3 * q + 1], dz = zi - p[3 * q + 2];
      r2[q] = dx * dx + dy * dy + dz * dz;
    }
  }
}

// The same with the candidates' image known: d = (x_i - p_q) - s (s = n L of the run of cells,
// exact), then the minimum image only on the axes of `rest` (periodic axes the stencil covers
// whole). Equal to squared_distances for every candidate whose image within the horizon is s.
inline void squared_distances_shifted(double xi, double yi, double zi, const double* __restrict p, std::size_t m,
                                      const double s[3], const Periodicity& rest, double* __restrict r2) {
  const double sx = s[0], sy = s[1], sz = s[2];
  if (rest.any) {
    for (std::size_t q = 0; q < m; ++q) {
      double dx = (xi - p[3 * q]) - sx, dy = (yi - p[3 * q + 1]) - sy, dz = (zi - p[3 * q + 2]) - sz;
      rest.apply(dx, dy, dz);
      r2[q] = dx * dx + dy * dy + dz * dz;
    }
  } else {
    for (std::size_t q = 0; q < m; ++q) {
      const double dx = (xi - p[3 * q]) - sx, dy = (yi - p[3 * q + 1]) - sy, dz = (zi - p[3 * q + 2]) - sz;
      r2[q] = dx * dx + dy * dy + dz * dz;
    }
  }
}

}  // namespace cg::pd
