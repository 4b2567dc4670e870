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

// Topology::chain: each atom's bond to the next in id order (the last to the first if periodic).
NeighbourList chain_neighbours(const Box& box, const std::vector<double>& x) {
  const std::size_t N = x.size() / 3;
  NeighbourList nl;
  nl.offset.assign(N + 1, 0);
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

// Fractional positions (wrapped into [0, 1) along periodic directions) and, along the others,
// their extent.
struct Fractional {
  std::vector<Eigen::Vector3d> s;
  std::array<double, 3> smin{0, 0, 0}, smax{1, 1, 1};
};
Fractional fractional(const Box& box, const Eigen::Matrix3d& Hi, const std::vector<double>& x) {
  const std::size_t N = x.size() / 3;
  const Eigen::Vector3d lo(box.lo[0], box.lo[1], box.lo[2]);
  Fractional f;
  f.s.resize(N);
  for (int k = 0; k < 3; ++k)
    if (!box.periodic[k]) f.smin[k] = 1e300, f.smax[k] = -1e300;
  for (std::size_t i = 0; i < N; ++i) {
    Eigen::Vector3d si = Hi * (Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]) - lo);
    for (int k = 0; k < 3; ++k) {
      if (box.periodic[k]) {
        si[k] -= std::floor(si[k]);
        if (si[k] >= 1.0) si[k] = 0.0;
      } else {
        f.smin[k] = std::min(f.smin[k], si[k]);
        f.smax[k] = std::max(f.smax[k], si[k]);
      }
    }
    f.s[i] = si;
  }
  return f;
}

// Cell bins in fractional coordinates: nb bins of width bw from org per direction, plus `layer`
// bins of images on each periodic side; nimg image shifts reach the cutoff.
struct BinGrid {
  std::array<int, 3> nb{}, layer{}, nimg{}, tot{};
  std::array<double, 3> bw{}, org{};
  void bin_of(const Eigen::Vector3d& q, std::array<int, 3>& b) const {
    for (int k = 0; k < 3; ++k) {
      int v = static_cast<int>(std::floor((q[k] - org[k]) / bw[k])) + layer[k];
      b[k] = std::clamp(v, 0, tot[k] - 1);
    }
  }
  std::size_t index(const std::array<int, 3>& b) const {
    return (static_cast<std::size_t>(b[0]) * tot[1] + b[1]) * tot[2] + b[2];
  }
  std::size_t size() const { return static_cast<std::size_t>(tot[0]) * tot[1] * tot[2]; }
};
BinGrid bin_grid(const Box& box, const Fractional& f, const std::array<double, 3>& w, double rc) {
  const std::size_t N = f.s.size();
  BinGrid g;
  for (int k = 0; k < 3; ++k) {
    const double reach = rc / w[k];  // fractional reach
    if (box.periodic[k]) {
      g.nb[k] = std::max(1, static_cast<int>(std::floor(1.0 / reach)));
      g.bw[k] = 1.0 / g.nb[k];
      g.org[k] = 0;
      g.layer[k] = static_cast<int>(std::ceil(reach / g.bw[k]));
      g.nimg[k] = static_cast<int>(std::ceil(reach)) + 1;
    } else {
      const double span = N ? f.smax[k] - f.smin[k] : 0.0;
      g.nb[k] = std::max(1, static_cast<int>(std::floor(span / reach)));
      g.nb[k] = std::min(g.nb[k], 1 << 12);
      g.bw[k] = span > 0 ? span / g.nb[k] : 1.0;
      if (g.bw[k] < reach) g.bw[k] = std::max(g.bw[k], span / g.nb[k]);
      g.org[k] = N ? f.smin[k] : 0.0;
      g.layer[k] = 0;
      g.nimg[k] = 0;
    }
    g.tot[k] = g.nb[k] + 2 * g.layer[k];
  }
  return g;
}

// Points: the atoms, then their periodic images within reach of the box.
std::vector<Point> image_points(const Box& box, const Fractional& f, const BinGrid& g, const std::array<double, 3>& w,
                                double rc) {
  const std::size_t N = f.s.size();
  std::vector<Point> pts;
  pts.reserve(N * 2);
  for (std::size_t i = 0; i < N; ++i) pts.push_back({static_cast<std::int32_t>(i), {0, 0, 0}, f.s[i]});
  for (std::size_t i = 0; i < N; ++i) {
    for (int a = -g.nimg[0]; a <= g.nimg[0]; ++a)
      for (int b = -g.nimg[1]; b <= g.nimg[1]; ++b)
        for (int c = -g.nimg[2]; c <= g.nimg[2]; ++c) {
          if (a == 0 && b == 0 && c == 0) continue;
          const std::array<int, 3> n{a, b, c};
          Eigen::Vector3d q = f.s[i] + Eigen::Vector3d(a, b, c);
          bool keep = true;
          for (int k = 0; k < 3 && keep; ++k)
            if (box.periodic[k]) keep = q[k] >= -rc / w[k] && q[k] < 1.0 + rc / w[k];
          if (keep) pts.push_back({static_cast<std::int32_t>(i), n, q});
        }
  }
  return pts;
}

// Counting sort of the points by bin: the points of bin b are order[start[b] .. start[b+1]).
struct BinnedPoints {
  std::vector<std::size_t> start, order;
};
BinnedPoints bin_points(const std::vector<Point>& pts, const BinGrid& g) {
  BinnedPoints bp;
  bp.start.assign(g.size() + 1, 0);
  std::vector<std::size_t> pbin(pts.size());
  for (std::size_t p = 0; p < pts.size(); ++p) {
    std::array<int, 3> b;
    g.bin_of(pts[p].s, b);
    pbin[p] = g.index(b);
    ++bp.start[pbin[p] + 1];
  }
  for (std::size_t b = 0; b < g.size(); ++b) bp.start[b + 1] += bp.start[b];
  bp.order.assign(pts.size(), 0);  // (resize() draws a false -Wnull-dereference from GCC 12 -O2)
  std::vector<std::size_t> fill(bp.start.begin(), bp.start.end() - 1);
  for (std::size_t p = 0; p < pts.size(); ++p) bp.order[fill[pbin[p]]++] = p;
  return bp;
}
}  // namespace

NeighbourList build_neighbours(const Box& box, const std::vector<double>& x, double rc, Topology topology) {
  if (topology == Topology::chain) return chain_neighbours(box, x);
  if (!(rc > 0) || !std::isfinite(rc)) throw Error("neighbour list: cutoff must be positive and finite");
  const std::size_t N = x.size() / 3;
  const Eigen::Matrix3d H = box.h();
  const double V = std::abs(H.determinant());
  std::array<double, 3> w{};  // widths between opposite faces
  for (int k = 0; k < 3; ++k) w[k] = V / H.col((k + 1) % 3).cross(H.col((k + 2) % 3)).norm();
  const Fractional f = fractional(box, H.inverse(), x);
  const BinGrid g = bin_grid(box, f, w, rc);
  const std::vector<Point> pts = image_points(box, f, g, w, rc);
  const BinnedPoints bp = bin_points(pts, g);

  NeighbourList nl;
  nl.offset.assign(N + 1, 0);
  std::array<int, 3> scan{};
  for (int k = 0; k < 3; ++k) scan[k] = box.periodic[k] ? g.layer[k] : 1;
  const double rc2 = rc * rc;
  std::vector<std::size_t> found;  // points within the cutoff of atom i
  for (std::size_t i = 0; i < N; ++i) {
    nl.offset[i] = nl.j.size();
    std::array<int, 3> b;
    g.bin_of(f.s[i], b);
    found.clear();
    for (int a = std::max(0, b[0] - scan[0]); a <= std::min(g.tot[0] - 1, b[0] + scan[0]); ++a)
      for (int bb = std::max(0, b[1] - scan[1]); bb <= std::min(g.tot[1] - 1, b[1] + scan[1]); ++bb)
        for (int c = std::max(0, b[2] - scan[2]); c <= std::min(g.tot[2] - 1, b[2] + scan[2]); ++c) {
          const std::size_t bin = g.index({a, bb, c});
          for (std::size_t q = bp.start[bin]; q < bp.start[bin + 1]; ++q) {
            const Point& P = pts[bp.order[q]];
            const auto j = static_cast<std::size_t>(P.owner);
            if (j < i || (j == i && !positive_image(P.n))) continue;
            if ((H * (P.s - f.s[i])).squaredNorm() < rc2) found.push_back(bp.order[q]);
          }
        }
    std::sort(found.begin(), found.end());  // deterministic order: by point index
    for (const std::size_t p : found) {
      const Eigen::Vector3d d = H * (pts[p].s - f.s[i]);
      nl.j.push_back(pts[p].owner);
      nl.d.insert(nl.d.end(), {d[0], d[1], d[2]});
    }
  }
  nl.offset[N] = nl.j.size();
  return nl;
}

}  // namespace cg::potential
