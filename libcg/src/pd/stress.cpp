// The PD stress tensor from pairwise forces (cg/pd/stress.hpp).
#include "cg/pd/stress.hpp"

#include <algorithm>
#include <cmath>

#include "cg/core/error.hpp"

namespace cg::pd {
namespace {

// Adds w * g ⊗ xi of pair q to out[0..9).
inline void add_outer(double* out, const PairForces& p, std::size_t q, double w) {
  for (std::size_t a = 0; a < 3; ++a)
    for (std::size_t b = 0; b < 3; ++b) out[3 * a + b] += w * p.g[3 * q + a] * p.xi[3 * q + b];
}

void check_3d_orthogonal(const Box& box, const char* what) {
  if (box.triclinic()) throw Error(std::string(what) + ": the PD stress field needs an orthogonal box");
}

// Grid index range [i0, i1] along axis d that the interval [a, b] (length) can reach.
void index_range(const StressGrid& gr, std::size_t d, double a, double b, long& i0, long& i1) {
  const double h = gr.box.len[d] / gr.shape[d];
  i0 = static_cast<long>(std::ceil((a - gr.box.lo[d]) / h - 0.5));
  i1 = static_cast<long>(std::floor((b - gr.box.lo[d]) / h - 0.5));
  if (!gr.box.periodic[d]) {
    i0 = std::max(i0, 0L);
    i1 = std::min(i1, static_cast<long>(gr.shape[d]) - 1);
  }
}

// B of one pair at every grid point it reaches: (linear index, value) into `hits`.
void pair_hits(const StressGrid& gr, const density::Kernel& K, const Eigen::Vector3d& p0, const Eigen::Vector3d& xi,
               std::vector<std::pair<std::size_t, double>>& hits) {
  hits.clear();
  const Eigen::Vector3d he = K.half_extent();
  long lo[3], hi[3];
  double h[3];
  for (std::size_t d = 0; d < 3; ++d) {
    const double a = std::min(p0[static_cast<long>(d)], p0[static_cast<long>(d)] + xi[static_cast<long>(d)]);
    const double b = std::max(p0[static_cast<long>(d)], p0[static_cast<long>(d)] + xi[static_cast<long>(d)]);
    index_range(gr, d, a - he[static_cast<long>(d)], b + he[static_cast<long>(d)], lo[d], hi[d]);
    h[d] = gr.box.len[d] / gr.shape[d];
  }
  for (long a = lo[0]; a <= hi[0]; ++a)
    for (long b = lo[1]; b <= hi[1]; ++b)
      for (long c = lo[2]; c <= hi[2]; ++c) {
        const Eigen::Vector3d x(gr.box.lo[0] + (a + 0.5) * h[0], gr.box.lo[1] + (b + 0.5) * h[1],
                                gr.box.lo[2] + (c + 0.5) * h[2]);
        // B = ∫ psi(x - p0 - λ xi) dλ = Kernel::bond(y, d) with y = x - p0, d = xi.
        const double B = K.bond(x - p0, xi);
        if (B == 0.0) continue;
        auto wrap = [&](long i, int n) { return static_cast<std::size_t>(((i % n) + n) % n); };
        const std::size_t lin = (wrap(a, gr.shape[0]) * static_cast<std::size_t>(gr.shape[1]) + wrap(b, gr.shape[1])) *
                                    static_cast<std::size_t>(gr.shape[2]) +
                                wrap(c, gr.shape[2]);
        hits.emplace_back(lin, B);
      }
}

}  // namespace

std::array<double, 3> StressGrid::point(std::size_t g) const {
  const std::size_t n1 = static_cast<std::size_t>(shape[1]), n2 = static_cast<std::size_t>(shape[2]);
  const std::size_t idx[3] = {g / (n1 * n2), (g / n2) % n1, g % n2};
  std::array<double, 3> x{};
  for (std::size_t d = 0; d < 3; ++d) x[d] = box.lo[d] + (static_cast<double>(idx[d]) + 0.5) * box.len[d] / shape[d];
  return x;
}

std::vector<double> pair_force_density(const PairForces& p, const double* vol, std::size_t n) {
  std::vector<double> f(3 * n, 0.0);
  for (std::size_t q = 0; q < p.size(); ++q)
    for (std::size_t d = 0; d < 3; ++d) {
      f[3 * p.i[q] + d] += vol[p.j[q]] * p.g[3 * q + d];
      f[3 * p.j[q] + d] -= vol[p.i[q]] * p.g[3 * q + d];
    }
  return f;
}

std::vector<double> node_stress(const PairForces& p, const double* vol, std::size_t n) {
  std::vector<double> s(9 * n, 0.0);
  // Pair (i, j) enters nu_i as 1/2 V_j g ⊗ xi and nu_j as 1/2 V_i (-g) ⊗ (-xi).
  for (std::size_t q = 0; q < p.size(); ++q) {
    add_outer(&s[9 * p.i[q]], p, q, 0.5 * vol[p.j[q]]);
    add_outer(&s[9 * p.j[q]], p, q, 0.5 * vol[p.i[q]]);
  }
  return s;
}

std::vector<double> stress_field_grid(const PairForces& p, const double* x0, const double* vol, const StressGrid& grid,
                                      const density::Kernel& kernel, bool grid_normalize) {
  check_3d_orthogonal(grid.box, "stress_field_grid");
  if (grid.size() == 0) throw Error("stress_field_grid: empty grid");
  const double dV = grid.box.volume() / static_cast<double>(grid.size());
  std::vector<double> out(9 * grid.size(), 0.0);
  std::vector<std::pair<std::size_t, double>> hits;
  for (std::size_t q = 0; q < p.size(); ++q) {
    const Eigen::Vector3d p0(x0[3 * p.i[q]], x0[3 * p.i[q] + 1], x0[3 * p.i[q] + 2]);
    const Eigen::Vector3d xi(p.xi[3 * q], p.xi[3 * q + 1], p.xi[3 * q + 2]);
    pair_hits(grid, kernel, p0, xi, hits);
    double sum = 0;
    for (const auto& h : hits) sum += h.second;
    if (sum == 0) continue;
    const double scale = (grid_normalize ? 1.0 / (sum * dV) : 1.0) * vol[p.i[q]] * vol[p.j[q]];
    for (const auto& h : hits) add_outer(&out[9 * h.first], p, q, scale * h.second);
  }
  return out;
}

std::vector<double> stress_field_points(const PairForces& p, const double* x0, const double* vol,
                                        const std::vector<std::array<double, 3>>& points, const Box& box,
                                        const density::Kernel& kernel) {
  check_3d_orthogonal(box, "stress_field_points");
  std::vector<double> out(9 * points.size(), 0.0);
  const Eigen::Vector3d he = kernel.half_extent();
  for (std::size_t q = 0; q < p.size(); ++q) {
    const Eigen::Vector3d p0(x0[3 * p.i[q]], x0[3 * p.i[q] + 1], x0[3 * p.i[q] + 2]);
    const Eigen::Vector3d xi(p.xi[3 * q], p.xi[3 * q + 1], p.xi[3 * q + 2]);
    const Eigen::Vector3d mid = p0 + 0.5 * xi, reach = 0.5 * xi.cwiseAbs() + he;
    const double w = vol[p.i[q]] * vol[p.j[q]];
    for (std::size_t k = 0; k < points.size(); ++k) {
      Eigen::Vector3d y(points[k][0] - mid[0], points[k][1] - mid[1], points[k][2] - mid[2]);
      for (long d = 0; d < 3; ++d)
        if (box.periodic[static_cast<std::size_t>(d)])
          y[d] -= box.len[static_cast<std::size_t>(d)] * std::round(y[d] / box.len[static_cast<std::size_t>(d)]);
      if ((y.cwiseAbs() - reach).maxCoeff() > 0) continue;
      const double B = kernel.bond(y + 0.5 * xi, xi);
      if (B != 0.0) add_outer(&out[9 * k], p, q, w * B);
    }
  }
  return out;
}

std::array<double, 6> sym6(const double* m, double s) {
  return {s * m[0], s * m[4], s * m[8], 0.5 * s * (m[1] + m[3]), 0.5 * s * (m[2] + m[6]), 0.5 * s * (m[5] + m[7])};
}

}  // namespace cg::pd
