#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"

namespace cg::body {

Eigen::Vector3d Grid::position(std::size_t I) const {
  const auto m = index(I);
  return {lo[0] + (m[0] + 0.5) * h[0], lo[1] + (m[1] + 0.5) * h[1], lo[2] + (m[2] + 0.5) * h[2]};
}
std::array<int, 3> Grid::index(std::size_t I) const {
  const auto i = static_cast<int>(I % static_cast<std::size_t>(n[0]));
  const auto r = I / static_cast<std::size_t>(n[0]);
  return {i, static_cast<int>(r % static_cast<std::size_t>(n[1])),
          static_cast<int>(r / static_cast<std::size_t>(n[1]))};
}
long Grid::offset(std::size_t I, const std::array<int, 3>& m) const {
  auto c = index(I);
  for (int d = 0; d < 3; ++d) {
    int v = c[d] + m[d];
    if (periodic[d]) {
      v %= n[d];
      if (v < 0) v += n[d];
    } else if (v < 0 || v >= n[d]) {
      return -1;
    }
    c[d] = v;
  }
  return c[0] + static_cast<long>(n[0]) * (c[1] + static_cast<long>(n[1]) * c[2]);
}
double Grid::cell_measure() const {
  double v = 1;
  for (int d = 0; d < dimension; ++d) v *= h[d];
  return v;
}

std::vector<GridSplit> split_on_grid(const Grid& g, std::size_t I, const Eigen::Vector3d& xi) {
  // 1D weights per dimension.
  std::array<std::array<double, 3>, 3> w{};
  std::array<int, 3> base{0, 0, 0};
  for (int d = 0; d < 3; ++d) {
    if (d >= g.dimension) {
      if (std::abs(xi[d]) > 1e-12 * (1 + xi.norm()))
        throw Error("grid bonds: a bond has a component along an unused dimension");
      w[d] = {0, 1, 0};
      continue;
    }
    const double s = xi[d] / g.h[d];
    base[d] = static_cast<int>(std::lround(s));
    if (!g.periodic[d] && g.n[d] >= 3) {
      // Keep the 3-point stencil inside a non-periodic grid (extrapolating weights keep the
      // moments too); with fewer than 3 nodes partners outside are cut below.
      const int c = g.index(I)[d];
      base[d] = std::clamp(base[d], 1 - c, g.n[d] - 2 - c);
    }
    const double t = s - base[d];
    if (std::abs(t) < 1e-10) {
      w[d] = {0, 1, 0};
    } else {
      w[d] = {0.5 * t * (t - 1), 1 - t * t, 0.5 * t * (t + 1)};
    }
  }
  std::vector<GridSplit> out;
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c)
      for (int e = 0; e < 3; ++e) {
        const double N3 = w[0][a] * w[1][c] * w[2][e];
        if (N3 == 0) continue;
        const std::array<int, 3> m{base[0] + a - 1, base[1] + c - 1, base[2] + e - 1};
        if (m[0] == 0 && m[1] == 0 && m[2] == 0) continue;  // zero-length: no energy
        const long J = g.offset(I, m);
        if (J < 0) continue;  // partner outside a non-periodic grid: the bond is cut
        out.push_back({m, N3, static_cast<std::size_t>(J)});
      }
  return out;
}

Grid grid_of(const Body& b) {
  if (b.grid_shape[0] < 1 || b.grid_shape[1] < 1 || b.grid_shape[2] < 1)
    throw Error(b.source + ": not a grid body (" + b.kind + ": no grid_shape)");
  Grid g;
  g.dimension = b.dimension;
  g.n = b.grid_shape;
  g.h = b.grid_spacing;
  g.lo = b.box.lo;
  g.periodic = b.box.periodic;
  return g;
}

void grid_bonds_from_terms(Body& b, const Grid& g,
                           const std::function<void(std::size_t, std::vector<LinearTerm>&)>& terms) {
  if (g.size() != b.nodes()) throw Error("grid bonds: grid and body sizes differ");
  const std::size_t N = b.nodes();
  struct Acc {
    std::int32_t j;
    Eigen::Vector3d zeta;
    Eigen::Vector3d f0 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  };
  std::vector<std::vector<Acc>> bonds(N);
  bool unused_component = false;
#pragma omp parallel for schedule(dynamic, 8)
  for (std::size_t I = 0; I < N; ++I) {
    std::map<std::array<int, 3>, Acc> acc;
    std::vector<LinearTerm> list;
    terms(I, list);
    for (const LinearTerm& lt : list) {
      std::vector<GridSplit> split;
      try {
        split = split_on_grid(g, I, lt.xi);
      } catch (const Error&) {
#pragma omp atomic write
        unused_component = true;
        continue;
      }
      for (const GridSplit& sp : split) {
        auto it = acc.find(sp.m);
        if (it == acc.end()) {
          Acc n;
          n.j = static_cast<std::int32_t>(sp.node);
          n.zeta = Eigen::Vector3d(sp.m[0] * g.h[0], sp.m[1] * g.h[1], sp.m[2] * g.h[2]);
          it = acc.emplace(sp.m, n).first;
        }
        const double s = sp.weight / b.volume[sp.node];
        it->second.f0 += s * lt.g;
        it->second.C += s * lt.K;
      }
    }
    for (auto& [m, a] : acc) bonds[I].push_back(a);
  }
  if (unused_component) throw Error("grid bonds: a bond has a component along an unused dimension");
  b.offsets.assign(N + 1, 0);
  for (std::size_t I = 0; I < N; ++I) b.offsets[I + 1] = b.offsets[I] + static_cast<std::int64_t>(bonds[I].size());
  const auto nnz = static_cast<std::size_t>(b.offsets[N]);
  b.partner.resize(nnz);
  b.zeta.resize(3 * nnz);
  b.f0.resize(3 * nnz);
  b.C.resize(9 * nnz);
  b.family_of_bond.assign(nnz, -1);
  for (std::size_t I = 0; I < N; ++I) {
    auto k = static_cast<std::size_t>(b.offsets[I]);
    for (const auto& a : bonds[I]) {
      b.partner[k] = a.j;
      for (int r = 0; r < 3; ++r) {
        b.zeta[3 * k + r] = a.zeta[r];
        b.f0[3 * k + r] = a.f0[r];
        for (int c = 0; c < 3; ++c) b.C[9 * k + 3 * r + c] = a.C(r, c);
      }
      ++k;
    }
  }
}

}  // namespace cg::body

namespace cg::body {
void grid_bonds_from_family(Body& b, const Grid& g, int quadrature) {
  BondEvaluator ev(b.potential, quadrature);
  grid_bonds_from_terms(b, g, [&](std::size_t I, std::vector<LinearTerm>& out) {
    for (auto f = static_cast<std::size_t>(b.family_offsets[I]); f < static_cast<std::size_t>(b.family_offsets[I + 1]);
         ++f) {
      const FamilyBond& fb = b.family[f];
      LinearTerm t;
      t.xi = fb.xi;
      ev.energy(fb, fb.xi, &t.g, &t.K);
      t.g *= fb.weight;
      t.K *= fb.weight;
      out.push_back(t);
    }
  });
}
}  // namespace cg::body
