#include "cg/potential/neighbours.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "cg/core/error.hpp"

namespace cg::potential {

namespace {
struct Point {
  std::int32_t owner;
  std::array<int, 3> n;  // image
  Eigen::Vector3d s;     // fractional (wrapped + n)
};
bool positive_image(const std::array<int, 3>& n) {
  if (n[0] != 0) return n[0] > 0;
  if (n[1] != 0) return n[1] > 0;
  return n[2] > 0;
}
}  // namespace

NeighbourList build_neighbours(const Box& box, const std::vector<double>& x, double rc, Topology topology) {
  const std::size_t N = x.size() / 3;
  NeighbourList nl;
  nl.offset.assign(N + 1, 0);
  if (topology == Topology::chain) {
    for (std::size_t k = 0; k < N; ++k) {
      nl.offset[k] = nl.j.size();
      std::size_t next = k + 1;
      if (next == N) {
        if (!box.periodic[0] || N < 3) continue;
        next = 0;
      }
      Eigen::Vector3d d(x[3 * next] - x[3 * k], x[3 * next + 1] - x[3 * k + 1], x[3 * next + 2] - x[3 * k + 2]);
      d = box.minimum_image(d);
      nl.j.push_back(static_cast<std::int32_t>(next));
      nl.d.insert(nl.d.end(), {d[0], d[1], d[2]});
    }
    // the closing bond (N-1, 0) is stored at N-1 (not at min index): consumers treat entries as pairs.
    nl.offset[N] = nl.j.size();
    return nl;
  }
  if (!(rc > 0) || !std::isfinite(rc)) throw Error("neighbour list: cutoff must be positive and finite");
  const Eigen::Matrix3d H = box.h();
  const Eigen::Matrix3d Hi = H.inverse();
  const double V = std::abs(H.determinant());
  std::array<double, 3> w{};
  for (int k = 0; k < 3; ++k) w[k] = V / H.col((k + 1) % 3).cross(H.col((k + 2) % 3)).norm();
  const Eigen::Vector3d lo(box.lo[0], box.lo[1], box.lo[2]);

  std::vector<Eigen::Vector3d> s(N);
  std::array<double, 3> smin{0, 0, 0}, smax{1, 1, 1};
  for (int k = 0; k < 3; ++k)
    if (!box.periodic[k]) smin[k] = 1e300, smax[k] = -1e300;
  for (std::size_t i = 0; i < N; ++i) {
    Eigen::Vector3d si = Hi * (Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]) - lo);
    for (int k = 0; k < 3; ++k) {
      if (box.periodic[k]) {
        si[k] -= std::floor(si[k]);
        if (si[k] >= 1.0) si[k] = 0.0;
      } else {
        smin[k] = std::min(smin[k], si[k]);
        smax[k] = std::max(smax[k], si[k]);
      }
    }
    s[i] = si;
  }
  std::array<int, 3> nb{}, layer{}, nimg{};
  std::array<double, 3> bw{}, org{};
  for (int k = 0; k < 3; ++k) {
    const double reach = rc / w[k];  // fractional reach
    if (box.periodic[k]) {
      nb[k] = std::max(1, static_cast<int>(std::floor(1.0 / reach)));
      bw[k] = 1.0 / nb[k];
      org[k] = 0;
      layer[k] = static_cast<int>(std::ceil(reach / bw[k]));
      nimg[k] = static_cast<int>(std::ceil(reach)) + 1;
    } else {
      const double span = N ? smax[k] - smin[k] : 0.0;
      nb[k] = std::max(1, static_cast<int>(std::floor(span / reach)));
      nb[k] = std::min(nb[k], 1 << 12);
      bw[k] = span > 0 ? span / nb[k] : 1.0;
      if (bw[k] < reach) bw[k] = std::max(bw[k], span / nb[k]);
      org[k] = N ? smin[k] : 0.0;
      layer[k] = 0;
      nimg[k] = 0;
    }
  }
  // Points: atoms and their periodic images within reach of the box.
  std::vector<Point> pts;
  pts.reserve(N * 2);
  for (std::size_t i = 0; i < N; ++i) pts.push_back({static_cast<std::int32_t>(i), {0, 0, 0}, s[i]});
  for (std::size_t i = 0; i < N; ++i) {
    for (int a = -nimg[0]; a <= nimg[0]; ++a)
      for (int b = -nimg[1]; b <= nimg[1]; ++b)
        for (int c = -nimg[2]; c <= nimg[2]; ++c) {
          if (a == 0 && b == 0 && c == 0) continue;
          const std::array<int, 3> n{a, b, c};
          Eigen::Vector3d q = s[i] + Eigen::Vector3d(a, b, c);
          bool keep = true;
          for (int k = 0; k < 3 && keep; ++k)
            if (box.periodic[k]) keep = q[k] >= -rc / w[k] && q[k] < 1.0 + rc / w[k];
          if (keep) pts.push_back({static_cast<std::int32_t>(i), n, q});
        }
  }
  // Bins over [-layer, nb + layer) in each direction.
  std::array<int, 3> tot{};
  for (int k = 0; k < 3; ++k) tot[k] = nb[k] + 2 * layer[k];
  auto bin_of = [&](const Eigen::Vector3d& q, std::array<int, 3>& b) {
    for (int k = 0; k < 3; ++k) {
      int v = static_cast<int>(std::floor((q[k] - org[k]) / bw[k])) + layer[k];
      b[k] = std::clamp(v, 0, tot[k] - 1);
    }
  };
  const std::size_t nbins = static_cast<std::size_t>(tot[0]) * tot[1] * tot[2];
  std::vector<std::size_t> start(nbins + 1, 0);
  std::vector<std::size_t> pbin(pts.size());
  for (std::size_t p = 0; p < pts.size(); ++p) {
    std::array<int, 3> b;
    bin_of(pts[p].s, b);
    pbin[p] = (static_cast<std::size_t>(b[0]) * tot[1] + b[1]) * tot[2] + b[2];
    ++start[pbin[p] + 1];
  }
  for (std::size_t b = 0; b < nbins; ++b) start[b + 1] += start[b];
  std::vector<std::size_t> order(pts.size()), fill(start.begin(), start.end() - 1);
  for (std::size_t p = 0; p < pts.size(); ++p) order[fill[pbin[p]]++] = p;

  std::array<int, 3> scan{};
  for (int k = 0; k < 3; ++k) scan[k] = box.periodic[k] ? layer[k] : 1;
  const double rc2 = rc * rc;
  std::vector<std::pair<std::size_t, std::size_t>> found;  // (point, unused)
  for (std::size_t i = 0; i < N; ++i) {
    nl.offset[i] = nl.j.size();
    std::array<int, 3> b;
    bin_of(s[i], b);
    found.clear();
    for (int a = std::max(0, b[0] - scan[0]); a <= std::min(tot[0] - 1, b[0] + scan[0]); ++a)
      for (int bb = std::max(0, b[1] - scan[1]); bb <= std::min(tot[1] - 1, b[1] + scan[1]); ++bb)
        for (int c = std::max(0, b[2] - scan[2]); c <= std::min(tot[2] - 1, b[2] + scan[2]); ++c) {
          const std::size_t bin = (static_cast<std::size_t>(a) * tot[1] + bb) * tot[2] + c;
          for (std::size_t q = start[bin]; q < start[bin + 1]; ++q) {
            const Point& P = pts[order[q]];
            const auto j = static_cast<std::size_t>(P.owner);
            if (j < i || (j == i && !positive_image(P.n))) continue;
            const Eigen::Vector3d d = H * (P.s - s[i]);
            if (d.squaredNorm() < rc2) found.push_back({order[q], 0});
          }
        }
    // Deterministic order: by point index.
    std::sort(found.begin(), found.end());
    for (const auto& f : found) {
      const Point& P = pts[f.first];
      const Eigen::Vector3d d = H * (P.s - s[i]);
      nl.j.push_back(P.owner);
      nl.d.insert(nl.d.end(), {d[0], d[1], d[2]});
    }
  }
  nl.offset[N] = nl.j.size();
  return nl;
}

}  // namespace cg::potential
