#include "cg/density/fields.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "cg/core/error.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"

namespace cg::density {

const std::vector<FieldDef>& field_defs() {
  static const std::vector<FieldDef> d = {
      {"mass_density", 1, Dim::mass_density},
      {"number_density", 1, Dim::number_density},
      {"momentum_density", 3, Dim::momentum_density},
      {"velocity", 3, Dim::velocity},
      {"kinetic_energy_density", 1, Dim::energy_density},
      {"potential_energy_density", 1, Dim::energy_density},
      {"stress_potential", 6, Dim::pressure},
      {"stress_kinetic", 6, Dim::pressure},
      {"stress", 6, Dim::pressure},
      {"temperature", 1, Dim::temperature},
  };
  return d;
}

int FieldComputer::total_components() {
  int n = 0;
  for (const auto& f : field_defs()) n += f.components;
  return n;
}

Eigen::Vector3d Sampling::position(std::size_t g, const Box& b) const {
  if (!is_grid()) return points[g];
  const std::size_t n12 = static_cast<std::size_t>(shape[1]) * shape[2];
  const std::size_t i = g / n12, j = (g / shape[2]) % shape[1], k = g % shape[2];
  return b.from_fractional(Eigen::Vector3d((i + 0.5) / shape[0], (j + 0.5) / shape[1], (k + 0.5) / shape[2]));
}

FieldComputer::FieldComputer(Kernel kernel, Sampling sampling, const potential::Potential* pot, const UnitSystem& units,
                             Normalization norm, int threads)
    : kernel_(std::move(kernel)),
      sampling_(std::move(sampling)),
      pot_(pot),
      units_(units),
      norm_(norm),
      threads_(threads > 0 ? threads : omp_get_max_threads()) {
  if (sampling_.size() == 0) throw UsageError("density: no sampling points (grid shape or points)");
  if (total_components() != 29) throw Error("density: internal error: field table and derive() disagree");
  if (sampling_.is_grid())
    for (int k = 0; k < 3; ++k)
      if (sampling_.shape[k] < 1) throw UsageError("density: grid shape entries must be >= 1");
}

namespace {
// Fractional half extents of the kernel support.
Eigen::Vector3d frac_reach(const Kernel& K, const Eigen::Matrix3d& Hi) {
  Eigen::Vector3d r;
  const bool radial = K.type() == KernelType::step || K.type() == KernelType::cubic_sphere ||
                      K.type() == KernelType::quartic_sphere || K.type() == KernelType::gaussian;
  const Eigen::Vector3d e = K.half_extent();
  for (int k = 0; k < 3; ++k)
    r[k] = radial ? K.radius() * Hi.row(k).norm()
                  : std::abs(Hi(k, 0)) * e[0] + std::abs(Hi(k, 1)) * e[1] + std::abs(Hi(k, 2)) * e[2];
  return r;
}

inline int imod(long a, int n) {
  if (a >= 0 && a < n) return static_cast<int>(a);  // the common cases without a division
  if (a < 0 && a >= -n) return static_cast<int>(a + n);
  if (a >= n && a < 2L * n) return static_cast<int>(a - n);
  long r = a % n;
  return static_cast<int>(r < 0 ? r + n : r);
}
// floor / ceil to an integer, inline (std::floor is a library call without SSE4.1); exact for
// |v| < 2^63 (callers: fractional coordinates times grid sizes).
inline long ifloor(double v) {
  const long i = static_cast<long>(v);
  return i - (v < static_cast<double>(i));
}
inline long iceil(double v) {
  const long i = static_cast<long>(v);
  return i + (v > static_cast<double>(i));
}

struct Range3 {
  std::array<long, 3> lo, hi;
  std::size_t count() const {
    std::size_t c = 1;
    for (int k = 0; k < 3; ++k) c *= hi[k] >= lo[k] ? static_cast<std::size_t>(hi[k] - lo[k] + 1) : 0;
    return c;
  }
};

Range3 index_range(const Eigen::Vector3d& smin, const Eigen::Vector3d& smax, const std::array<int, 3>& n) {
  Range3 r;
  for (int k = 0; k < 3; ++k) {
    r.lo[k] = iceil(smin[k] * n[k] - 0.5);
    r.hi[k] = ifloor(smax[k] * n[k] - 0.5);
  }
  return r;
}
}  // namespace

// Visits every grid point of range r: f(flat index or -1 when outside a non-periodic grid, y).
template <class F>
static void for_range(const Range3& r, const std::array<int, 3>& n, const std::array<bool, 3>& per,
                      const Eigen::Matrix3d& H, const Eigen::Vector3d& s0, F&& f) {
  const Eigen::Vector3d c0 = H.col(0) / n[0], c1 = H.col(1) / n[1], c2 = H.col(2) / n[2];
  const Eigen::Vector3d base = H * Eigen::Vector3d((r.lo[0] + 0.5) / n[0] - s0[0], (r.lo[1] + 0.5) / n[1] - s0[1],
                                                   (r.lo[2] + 0.5) / n[2] - s0[2]);
  for (long i = r.lo[0]; i <= r.hi[0]; ++i) {
    const bool oi = per[0] || (i >= 0 && i < n[0]);
    const long gi = per[0] ? imod(i, n[0]) : i;
    const Eigen::Vector3d yi = base + static_cast<double>(i - r.lo[0]) * c0;
    for (long j = r.lo[1]; j <= r.hi[1]; ++j) {
      const bool oj = oi && (per[1] || (j >= 0 && j < n[1]));
      const long gj = per[1] ? imod(j, n[1]) : j;
      Eigen::Vector3d y = yi + static_cast<double>(j - r.lo[1]) * c1;
      const long row = (gi * n[1] + gj) * n[2];
      for (long k = r.lo[2]; k <= r.hi[2]; ++k, y += c2) {
        const bool ok = oj && (per[2] || (k >= 0 && k < n[2]));
        const long gk = per[2] ? imod(k, n[2]) : k;
        f(ok ? row + gk : -1L, y);
      }
    }
  }
}

// Threads own slabs of the grid (ranges of the first index) and each adds only into its slab, in
// atom (bond) order: every grid value is the same sum in the same order for any thread count.
static std::pair<long, long> slab_of(int t, int T, int n0) {
  return {static_cast<long>(n0) * t / T, static_cast<long>(n0) * (t + 1) / T};
}
static bool range_touches(const std::array<long, 3>& lo, const std::array<long, 3>& hi, bool per, int n0, long s0,
                          long s1) {
  if (hi[0] < lo[0]) return false;
  if (per && hi[0] - lo[0] + 1 >= n0) return true;
  for (long i = lo[0]; i <= hi[0]; ++i) {
    const long g = per ? imod(i, n0) : i;
    if (g >= s0 && g < s1) return true;
  }
  return false;
}

// Specialised evaluators for the hot loops (same values as Kernel::operator() / bond()).
template <class F>
static void with_psi(const Kernel& K, F&& f) {
  const double R = K.radius(), iR2 = 1.0 / (R * R), iV = 1.0 / K.volume();
  switch (K.type()) {
    case KernelType::quartic_sphere: {
      const double c = 35.0 / 8.0 * iV;
      f([=](const Eigen::Vector3d& y) {
        const double q = 1.0 - y.squaredNorm() * iR2;
        return q > 0 ? c * q * q : 0.0;
      });
      break;
    }
    case KernelType::step:
      f([=](const Eigen::Vector3d& y) { return y.squaredNorm() * iR2 < 1.0 ? iV : 0.0; });
      break;
    case KernelType::cubic_sphere: {
      const double c = 5.0 * iV;
      f([=](const Eigen::Vector3d& y) {
        const double s2 = y.squaredNorm() * iR2;
        if (!(s2 < 1.0)) return 0.0;
        const double s = std::sqrt(s2);
        return c * (1 - 3 * s2 + 2 * s2 * s);
      });
      break;
    }
    default:
      f([&K](const Eigen::Vector3d& y) { return K(y); });
  }
}

template <class F>
static void with_bond(const Kernel& K, F&& f) {
  const double R = K.radius(), R2 = R * R, iR2 = 1.0 / R2, iV = 1.0 / K.volume();
  // λ interval of |y - λ d| < R within [0, 1]; false when empty.
  auto ball = [=](const Eigen::Vector3d& y, const Eigen::Vector3d& d, double dd, double& l0, double& l1) {
    const double yd = y.dot(d), c = y.squaredNorm() - R2;
    if (dd == 0) {
      l0 = 0, l1 = 1;
      return c < 0;
    }
    const double disc = yd * yd - dd * c;
    if (!(disc > 0)) return false;
    const double sq = std::sqrt(disc);
    l0 = std::max(0.0, (yd - sq) / dd);
    l1 = std::min(1.0, (yd + sq) / dd);
    return l1 > l0;
  };
  switch (K.type()) {
    case KernelType::quartic_sphere: {
      // (1 - r^2/R^2)^2 is a degree-4 polynomial in λ: 3-point Gauss–Legendre is exact.
      const double c = 35.0 / 8.0 * iV;
      const double x0 = 0.5 - 0.5 * std::sqrt(0.6), x2 = 0.5 + 0.5 * std::sqrt(0.6), w0 = 5.0 / 18.0, w1 = 8.0 / 18.0;
      f([=](const Eigen::Vector3d& y, const Eigen::Vector3d& d) {
        const double dd = d.squaredNorm();
        double l0, l1;
        if (!ball(y, d, dd, l0, l1)) return 0.0;
        const double len = l1 - l0;
        auto q2 = [&](double t) {
          const double lam = l0 + len * t;
          const double q = 1.0 - (y - lam * d).squaredNorm() * iR2;
          return q * q;
        };
        return c * len * (w0 * q2(x0) + w1 * q2(0.5) + w0 * q2(x2));
      });
      break;
    }
    case KernelType::step:
      f([=](const Eigen::Vector3d& y, const Eigen::Vector3d& d) {
        double l0, l1;
        return ball(y, d, d.squaredNorm(), l0, l1) ? (l1 - l0) * iV : 0.0;
      });
      break;
    default:
      f([&K](const Eigen::Vector3d& y, const Eigen::Vector3d& d) { return K.bond(y, d); });
  }
}

// Atoms binned for stamping: wrapped fractional positions in bin order (bins: grid rows along
// the first axis, at most 16 x 16 coarse bins across; stable counting sort), so consecutive
// stamps touch neighbouring memory and a thread can skip the rows that cannot reach its slab.
template <class AtomBins>
static void bin_atoms(const std::vector<double>& x, const Eigen::Matrix3d& Hi, const Eigen::Vector3d& lo,
                      const std::array<bool, 3>& per, const std::array<int, 3>& n, int T, AtomBins& b,
                      bool sort = true) {
  auto& sf = sort ? b.sf : b.s;  // unsorted: positions straight into the entries, in atom order
  auto& key = b.key;
  const std::size_t N = x.size() / 3;
  const int nb[3] = {n[0], std::min(n[1], 16), std::min(n[2], 16)};
  const std::size_t NB = static_cast<std::size_t>(nb[0]) * nb[1] * nb[2];
  sf.resize(N);
  key.resize(N);
  // Orthogonal box: Hi is diagonal (exact zeros off the diagonal), s_k = Hi_kk (x_k - lo_k) is the
  // same number as the full product.
  const bool diag = Hi(0, 1) == 0 && Hi(0, 2) == 0 && Hi(1, 0) == 0 && Hi(1, 2) == 0 && Hi(2, 0) == 0 && Hi(2, 1) == 0;
  const double d0 = Hi(0, 0), d1 = Hi(1, 1), d2 = Hi(2, 2);
#pragma omp parallel for num_threads(T) schedule(static)
  for (std::size_t a = 0; a < N; ++a) {
    Eigen::Vector3d s =
        diag ? Eigen::Vector3d(d0 * (x[3 * a] - lo[0]), d1 * (x[3 * a + 1] - lo[1]), d2 * (x[3 * a + 2] - lo[2]))
             : Eigen::Vector3d(Hi * (Eigen::Vector3d(x[3 * a], x[3 * a + 1], x[3 * a + 2]) - lo));
    long c[3];
    for (int k = 0; k < 3; ++k) {
      if (per[k]) s[k] -= static_cast<double>(ifloor(s[k]));
      c[k] = std::clamp(ifloor(s[k] * nb[k]), 0L, static_cast<long>(nb[k] - 1));
    }
    sf[a] = s;
    key[a] = static_cast<std::uint32_t>((c[0] * nb[1] + c[1]) * nb[2] + c[2]);
  }
  if (!sort) {  // one "row" holding every atom in atom order
    b.atom.resize(N);
    for (std::size_t a = 0; a < N; ++a) b.atom[a] = a;
    b.row.assign(static_cast<std::size_t>(nb[0]) + 1, N);
    b.row[0] = 0;
    return;
  }
  auto& start = b.start;
  start.assign(NB + 1, 0);
  for (std::size_t a = 0; a < N; ++a) ++start[key[a] + 1];
  for (std::size_t g = 0; g < NB; ++g) start[g + 1] += start[g];
  b.row.resize(static_cast<std::size_t>(nb[0]) + 1);
  for (int i = 0; i <= nb[0]; ++i) b.row[i] = start[static_cast<std::size_t>(i) * nb[1] * nb[2]];
  b.s.resize(N);
  b.atom.resize(N);
  for (std::size_t a = 0; a < N; ++a) {
    const std::size_t p = start[key[a]]++;
    b.s[p] = sf[a];
    b.atom[p] = a;
  }
}

// The first-axis rows of the grid whose atoms can reach slab [s0, s1): row bins within
// `margin` of the slab (periodically wrapped), as flags in ascending row order.
static void rows_near_slab(long s0, long s1, long margin, bool per, int n0, std::vector<char>& near) {
  near.assign(static_cast<std::size_t>(n0), 0);
  if (per && s1 - s0 + 2 * margin >= n0) {
    std::fill(near.begin(), near.end(), 1);
    return;
  }
  for (long i = s0 - margin; i < s1 + margin; ++i) {
    if (per)
      near[static_cast<std::size_t>(imod(i, n0))] = 1;
    else if (i >= 0 && i < n0)
      near[static_cast<std::size_t>(i)] = 1;
  }
}

// The nonzero values value(y) of one stamp over the grid points g of range r, in visiting order,
// into w and idx; returns their sum.
template <class V>
static double gather_stamp(const Range3& r, const std::array<int, 3>& n, const std::array<bool, 3>& per,
                           const Eigen::Matrix3d& H, const Eigen::Vector3d& s, const V& value, std::vector<double>& w,
                           std::vector<long>& idx) {
  w.clear();
  idx.clear();
  double sum = 0;
  for_range(r, n, per, H, s, [&](long g, const Eigen::Vector3d& y) {
    const double v = value(y);
    if (v != 0) {
      w.push_back(v);
      idx.push_back(g);
      sum += v;
    }
  });
  return sum;
}

// Weight factor of a stamp: 1, or with grid normalization 1/(sum dV) so the stamp sums to 1 over
// the grid. False when a normalized stamp caught no grid point.
static bool stamp_scale(bool grid_norm, double sum, double dV, double& scale) {
  scale = 1;
  if (!grid_norm) return true;
  if (!(sum > 0)) return false;
  scale = 1.0 / (sum * dV);
  return true;
}

// The 12 per-atom quantities an atom stamps (channel order of the raw accumulators): m, 1,
// m v (3), m v_i v_j (xx yy zz xy xz yz), potential energy.
static void atom_channels(const FrameInput& in, const std::vector<double>& epot, std::size_t a, double q[12],
                          int nc = 12) {
  const double m = (*in.mass)[a];
  if (nc == 2) {
    q[0] = m, q[1] = 1;
    return;
  }
  double vx = 0, vy = 0, vz = 0;
  if (in.v) vx = (*in.v)[3 * a], vy = (*in.v)[3 * a + 1], vz = (*in.v)[3 * a + 2];
  q[0] = m, q[1] = 1, q[2] = m * vx, q[3] = m * vy, q[4] = m * vz;
  q[5] = m * vx * vx, q[6] = m * vy * vy, q[7] = m * vz * vz, q[8] = m * vx * vy, q[9] = m * vx * vz,
  q[10] = m * vy * vz;
  q[11] = epot.empty() ? 0.0 : epot[a];
}

// Grid index along axis k of lattice index i: wrapped when periodic, -1 when off a non-periodic grid.
static inline long axis_index(long i, int n, bool per) {
  if (per) return imod(i, n);
  return i >= 0 && i < n ? i : -1;
}

// Range r lies inside the grid (no periodic wrap, no clipping).
static inline bool inside_grid(const Range3& r, const std::array<int, 3>& n) {
  return r.lo[0] >= 0 && r.lo[1] >= 0 && r.lo[2] >= 0 && r.hi[0] < n[0] && r.hi[1] < n[1] && r.hi[2] < n[2];
}

// o[u * nch + ch] += w[u] * scale * q[ch] for u < len, ch < nc (zero weights add zero).
__attribute__((always_inline)) static inline void add_row_fast(double* o, const double* w, long len, double scale,
                                                               const double* q, int nc, int nch) {
  if (nc == 2 && nch == 2) {  // (m, n) pairs: one 16-byte update per stamp
    typedef double v2d __attribute__((vector_size(16)));
    const v2d mq = {q[0], 1.0};
    for (long u = 0; u < len; ++u) {
      v2d acc;
      std::memcpy(&acc, o + 2 * u, sizeof acc);
      acc += (w[u] * scale) * mq;
      std::memcpy(o + 2 * u, &acc, sizeof acc);
    }
    return;
  }
  for (long u = 0; u < len; ++u) {
    const double ws = w[u] * scale;
    double* p = o + u * nch;
    for (int ch = 0; ch < nc; ++ch) p[ch] += ws * q[ch];
  }
}

// o[u * nch + ch] += w[u] * scale * q[ch] for u < len, ch < nc; returns the nonzero weights.
static inline std::uint64_t add_row(double* o, const double* w, long len, double scale, const double* q, int nc,
                                    int nch) {
  std::uint64_t nz = 0;
  if (nc == 2 && nch == 2) {  // (m, n) pairs: one 16-byte update per stamp
    typedef double v2d __attribute__((vector_size(16)));
    const v2d mq = {q[0], 1.0};
    for (long u = 0; u < len; ++u) {
      const double ws = w[u] * scale;
      v2d acc;
      std::memcpy(&acc, o + 2 * u, sizeof acc);
      acc += ws * mq;
      std::memcpy(o + 2 * u, &acc, sizeof acc);
      nz += w[u] != 0;
    }
    return nz;
  }
  for (long u = 0; u < len; ++u) {
    if (w[u] == 0) continue;
    ++nz;
    const double ws = w[u] * scale;
    double* p = o + u * nch;
    for (int ch = 0; ch < nc; ++ch) p[ch] += ws * q[ch];
  }
  return nz;
}

namespace {
// Threads only for enough work: ~2e5 lattice points of stamp boxes per thread (a histogram of
// 32000 atoms runs on one; on a busy machine every parallel region can cost a time slice).
int atom_stamp_threads(int threads, const std::array<int, 3>& n, const Eigen::Vector3d& reach, std::size_t atoms) {
  double box = 1;
  for (int k = 0; k < 3; ++k) box *= 2 * reach[k] * n[k] + 1;
  const double work = static_cast<double>(atoms) * box;
  return std::max(1, std::min({threads, n[0], static_cast<int>(std::min(work / 2e5, 1e6))}));
}

// What every atom-stamping strategy of one frame shares: the grid, the box, the kernel's
// constants and the output (point-major accumulators acc with stride nch, channels 0..nc-1).
// Set up once per frame; `empty` records an atom whose normalized stamp caught no grid point.
struct AtomStampContext {
  AtomStampContext(const Kernel& K, const Sampling& S, Normalization norm, int threads, const FrameInput& in_,
                   const std::vector<double>& epot_, std::vector<double>& acc_, int nch_);
  const FrameInput& in;
  const std::vector<double>& epot;
  double* acc;
  int nch;
  const Box& b;
  Eigen::Matrix3d H, Hi;
  Eigen::Vector3d lo, reach;
  std::array<int, 3> n;
  double dV;
  bool grid_norm;
  long plane;
  int T;   // threads
  int nc;  // atom channels written: 2 (mass, number) or 12
  KernelType kt;
  bool radial, ortho, hist;
  double hx, hy, hz, R, R2m, iR2, cq;
  long margin;
  double h3[3], iVc;
  std::array<double, 3> Lh;
  // |d0| below far[k]: the neighbouring lattice indices are farther than the half width L from
  // the atom (h - |d0| > L by 1e-9 h, far above the round-off of d), so only the nearest one is in.
  double far[3];
  mutable std::atomic<bool> empty{false};
  // The serial histogram of stamp_histogram_serial applies (one thread, mass and number only,
  // orthogonal box).
  bool serial_histogram() const {
    const bool hi_diag =
        Hi(0, 1) == 0 && Hi(0, 2) == 0 && Hi(1, 0) == 0 && Hi(1, 2) == 0 && Hi(2, 0) == 0 && Hi(2, 1) == 0;
    return hist && T == 1 && nc == 2 && hi_diag;
  }
};

AtomStampContext::AtomStampContext(const Kernel& K, const Sampling& S, Normalization norm, int threads,
                                   const FrameInput& in_, const std::vector<double>& epot_, std::vector<double>& acc_,
                                   int nch_)
    : in(in_), epot(epot_), acc(acc_.data()), nch(nch_), b(*in_.box) {
  H = b.h();
  Hi = H.inverse();
  lo = Eigen::Vector3d(b.lo[0], b.lo[1], b.lo[2]);
  n = S.shape;
  const std::size_t G = S.size();
  dV = std::abs(H.determinant()) / static_cast<double>(G);
  reach = frac_reach(K, Hi);
  grid_norm = norm == Normalization::grid;
  plane = static_cast<long>(n[1]) * n[2];
  T = atom_stamp_threads(threads, n, reach, in.x->size() / 3);
  const bool full = in.v != nullptr || !epot.empty();
  nc = full ? 12 : 2;
  kt = K.type();
  radial = kt == KernelType::step || kt == KernelType::cubic_sphere || kt == KernelType::quartic_sphere ||
           kt == KernelType::gaussian;
  ortho = !b.triclinic() && (radial || kt == KernelType::cell);
  hx = H(0, 0) / n[0], hy = H(1, 1) / n[1], hz = H(2, 2) / n[2];
  R = K.radius(), R2m = R * R * (1 + 1e-12), iR2 = 1.0 / (R * R);
  cq = 35.0 / 8.0 * (1.0 / K.volume());  // quartic_sphere: psi = cq (1 - r^2/R^2)^2
  margin = static_cast<long>(std::ceil(reach[0] * n[0])) + 2;
  h3[0] = hx, h3[1] = hy, h3[2] = hz;
  iVc = 1.0 / K.volume();
  Lh = K.lengths();
  hist = ortho && kt == KernelType::cell && Lh[0] <= 0.5 * hx * (1 + 1e-9) && Lh[1] <= 0.5 * hy * (1 + 1e-9) &&
         Lh[2] <= 0.5 * hz * (1 + 1e-9);
  for (int k = 0; k < 3; ++k) far[k] = h3[k] - Lh[k] - 1e-9 * h3[k];
}

// Per-thread scratch of the binned strategies, reused between atoms.
struct StampScratch {
  struct Row {
    long ii, jj, k0, len, nz;
    std::size_t off;
  };
  std::vector<Row> rows;
  std::vector<double> wbuf, w, kidx;
  std::vector<long> idx;
};

// Strategy 1, cell kernel no wider than the grid spacing (a histogram): atom a at fractional
// position s (slab [s0, s1) of grid rows) catches the lattice index nearest to it along each
// axis (its neighbours checked for rounding); the same predicate as the cell strategy.
void stamp_histogram_atom(const AtomStampContext& cx, std::size_t a, const Eigen::Vector3d& s, long s0, long s1,
                          std::uint64_t& my) {
  const auto& n = cx.n;
  const auto& b = cx.b;
  const auto& h3 = cx.h3;
  const auto& Lh = cx.Lh;
  long c3[3], cn[3];
  std::size_t cnt = 1;
  for (int k = 0; k < 3; ++k) {
    const double o = s[k] * n[k] - 0.5;
    const long ci = ifloor(o + 0.5);
    cn[k] = 0;
    c3[k] = ci;
    const double d0 = (static_cast<double>(ci) - o) * h3[k];
    if (std::abs(d0) <= cx.far[k]) {  // well inside: the neighbours are >= h - |d0| > L away
      cn[k] = d0 >= -Lh[k] && d0 < Lh[k];
      cnt *= static_cast<std::size_t>(cn[k]);
      continue;
    }
    for (long i = ci - 1; i <= ci + 1; ++i) {
      const double d = (static_cast<double>(i) - o) * h3[k];
      if (d >= -Lh[k] && d < Lh[k]) {
        if (cn[k] == 0) c3[k] = i;
        ++cn[k];
      }
    }
    cnt *= static_cast<std::size_t>(cn[k]);
  }
  double sum = cnt == 1 ? cx.iVc : 0.0;
  if (cnt > 1)
    for (std::size_t p = 0; p < cnt; ++p) sum += cx.iVc;
  double scale = 1;
  if (!stamp_scale(cx.grid_norm, sum, cx.dV, scale)) {
    cx.empty = true;
    return;
  }
  const double ws = cx.iVc * scale, m = (*cx.in.mass)[a];
  const int nch = cx.nch, nc = cx.nc;
  if (cnt == 1 && nc == 2) {  // the usual case: one point, mass and number
    const long gi = axis_index(c3[0], n[0], b.periodic[0]);
    if (gi < s0 || gi >= s1) return;
    const long gj = axis_index(c3[1], n[1], b.periodic[1]), gk = axis_index(c3[2], n[2], b.periodic[2]);
    if (gj < 0 || gk < 0) return;
    double* o = &cx.acc[static_cast<std::size_t>((gi * n[1] + gj) * n[2] + gk) * nch];
    o[0] += ws * m;
    o[1] += ws;
    ++my;
    return;
  }
  double q[12];
  if (nc > 2) atom_channels(cx.in, cx.epot, a, q, nc);
  for (long i = c3[0]; i < c3[0] + cn[0]; ++i) {
    const long gi = axis_index(i, n[0], b.periodic[0]);
    if (gi < s0 || gi >= s1) continue;
    for (long j = c3[1]; j < c3[1] + cn[1]; ++j) {
      const long gj = axis_index(j, n[1], b.periodic[1]);
      if (gj < 0) continue;
      for (long k = c3[2]; k < c3[2] + cn[2]; ++k) {
        const long gk = axis_index(k, n[2], b.periodic[2]);
        if (gk < 0) continue;
        double* o = &cx.acc[static_cast<std::size_t>((gi * n[1] + gj) * n[2] + gk) * nch];
        if (nc == 2) {
          o[0] += ws * m;
          o[1] += ws;
        } else {
          for (int ch = 0; ch < nc; ++ch) o[ch] += ws * q[ch];
        }
        ++my;
      }
    }
  }
}

// Strategy 2, the histogram on one thread with mass and number only (serial_histogram()):
// straight from the positions in input order (no binning). The common case -- along every axis
// the nearest lattice index is well inside the atom's cell -- is a few operations; every other
// atom takes stamp_histogram_atom. Fractional positions, predicate and weights are the binned
// path's expressions (same numbers). Returns the stamps.
std::uint64_t stamp_histogram_serial(const AtomStampContext& cx) {
  const auto& n = cx.n;
  const auto& Hi = cx.Hi;
  const double d[3] = {Hi(0, 0), Hi(1, 1), Hi(2, 2)}, lo3[3] = {cx.lo[0], cx.lo[1], cx.lo[2]};
  const double nd[3] = {static_cast<double>(n[0]), static_cast<double>(n[1]), static_cast<double>(n[2])};
  const bool per3[3] = {cx.b.periodic[0], cx.b.periodic[1], cx.b.periodic[2]};
  const double L3[3] = {cx.Lh[0], cx.Lh[1], cx.Lh[2]};
  double scale1 = 1;
  const bool ok1 = stamp_scale(cx.grid_norm, cx.iVc, cx.dV, scale1);
  const double ws1 = cx.iVc * scale1;
  const double* __restrict x = cx.in.x->data();
  const double* __restrict mass = cx.in.mass->data();
  double* __restrict accp = cx.acc;
  const std::size_t N = cx.in.x->size() / 3;
  const int nch = cx.nch;
  std::uint64_t my = 0;
  // In cell units, how far from its cell's centre an atom may be for the fast path: inside its
  // own cell and outside the neighbours' (L and h - L), by 1e-9 cells -- far above the
  // round-off between this t = v n and the general path's (v - floor v) n for |v| < 5 boxes.
  double lim[3];
  for (int k = 0; k < 3; ++k) lim[k] = (std::min(L3[k], cx.h3[k] - L3[k]) - 1e-9 * cx.h3[k]) / cx.h3[k];
  for (std::size_t a = 0; a < N; ++a) {
    long g[3];
    bool fast = ok1;
    for (int k = 0; k < 3; ++k) {
      const double v = d[k] * (x[3 * a + k] - lo3[k]);  // fractional coordinate (unwrapped)
      const double t = v * nd[k];
      long ci = ifloor(t);  // the cell (i/n, (i+1)/n] of point i, away from its faces
      const double f = t - static_cast<double>(ci);
      fast &= (std::abs(0.5 - f) < lim[k]) & (v > -4.0) & (v < 5.0);
      if (per3[k]) {
        if (ci < 0 || ci >= n[k]) ci = imod(ci, n[k]);
      } else {
        fast &= (ci >= 0) & (ci < n[k]);
      }
      g[k] = ci;
    }
    if (!fast) [[unlikely]] {
      Eigen::Vector3d sk;
      for (int k = 0; k < 3; ++k) {
        double v = d[k] * (x[3 * a + k] - lo3[k]);
        if (per3[k]) v -= static_cast<double>(ifloor(v));
        sk[k] = v;
      }
      stamp_histogram_atom(cx, a, sk, 0, n[0], my);
      continue;
    }
    double* o = accp + static_cast<std::size_t>((g[0] * n[1] + g[1]) * n[2] + g[2]) * nch;
    o[0] += ws1 * mass[a];
    o[1] += ws1;
    ++my;
  }
  return my;
}

// Strategy 3, orthogonal box and radial kernel, pass 1: for each (i, j) row of range r the z
// range of the sphere (widened by one point; psi decides exactly), weights into the dense buffer
// sc.wbuf in the lattice order of the general path, the rows into sc.rows. Returns the sum of the
// weights; *nrows_out the rows.
template <class Psi>
double radial_rows(const AtomStampContext& cx, const Psi& psi, const Eigen::Vector3d& s, const Range3& r,
                   StampScratch& sc, std::size_t* nrows_out) {
  const auto& n = cx.n;
  const double hx = cx.hx, hy = cx.hy, hz = cx.hz;
  const long L0 = r.hi[0] - r.lo[0] + 1, L1 = r.hi[1] - r.lo[1] + 1;
  if (sc.rows.size() < static_cast<std::size_t>(L0 * L1)) sc.rows.resize(static_cast<std::size_t>(L0 * L1));
  std::size_t nrows = 0;
  const std::size_t need = static_cast<std::size_t>(L0 * L1 * (r.hi[2] - r.lo[2] + 1));
  if (sc.wbuf.size() < need) sc.wbuf.resize(need);
  if (sc.kidx.size() < static_cast<std::size_t>(r.hi[2] - r.lo[2] + 1)) {
    sc.kidx.resize(static_cast<std::size_t>(r.hi[2] - r.lo[2] + 1));
    for (std::size_t u = 0; u < sc.kidx.size(); ++u) sc.kidx[u] = static_cast<double>(u);
  }
  const auto& kidx = sc.kidx;
  std::size_t used = 0;
  double sum = 0;
  const double ox = s[0] * n[0] - 0.5, oy = s[1] * n[1] - 0.5, oz = s[2] * n[2] - 0.5;
  for (long ii = 0; ii < L0; ++ii) {
    const double dx = (static_cast<double>(r.lo[0] + ii) - ox) * hx;
    for (long jj = 0; jj < L1; ++jj) {
      const double dy = (static_cast<double>(r.lo[1] + jj) - oy) * hy;
      const double dxy2 = dx * dx + dy * dy, rem = cx.R2m - dxy2;
      if (rem < 0) continue;
      // |k - oz| hz < sqrt(R^2 - dx^2 - dy^2); the 1e-12 margin of R2m covers the rounding
      const double hw = std::sqrt(rem) / hz;
      const long k0 = std::max(r.lo[2], iceil(oz - hw));
      const long k1 = std::min(r.hi[2], ifloor(oz + hw));
      if (k1 < k0) continue;
      const long len = k1 - k0 + 1;
      double* wr = &sc.wbuf[used];
      const double kd0 = static_cast<double>(k0);
      double rs = 0;  // row sum in lattice order (as the general path)
      long nz = 0;
      if (cx.kt == KernelType::quartic_sphere) {
        for (long u = 0; u < len; ++u) {  // psi of with_psi, polynomial in r^2 (no sqrt)
          const double dz = (kd0 + kidx[u] - oz) * hz;
          const double q = 1.0 - (dxy2 + dz * dz) * cx.iR2;
          const double v = q > 0 ? cx.cq * q * q : 0.0;
          wr[u] = v;
          rs += v;
          nz += v != 0;
        }
      } else {
        for (long u = 0; u < len; ++u) {
          const double v = psi(Eigen::Vector3d(dx, dy, (kd0 + kidx[u] - oz) * hz));
          wr[u] = v;
          rs += v;
          nz += v != 0;
        }
      }
      sum += rs;
      sc.rows[nrows++] = {ii, jj, k0, len, nz, used};
      used += static_cast<std::size_t>(len);
    }
  }
  *nrows_out = nrows;
  return sum;
}

// Strategy 3, pass 2: the weight rows of radial_rows added row by row to contiguous accumulators
// (grid rows [s0, s1) only), wrapped or clipped at the grid's faces.
template <class Psi>
void stamp_radial(const AtomStampContext& cx, const Psi& psi, std::size_t a, const Eigen::Vector3d& s, const Range3& r,
                  long s0, long s1, StampScratch& sc, std::uint64_t& my) {
  const auto& n = cx.n;
  const auto& b = cx.b;
  const int nc = cx.nc, nch = cx.nch;
  const long L0 = r.hi[0] - r.lo[0] + 1, L1 = r.hi[1] - r.lo[1] + 1;
  if (L0 <= 0 || L1 <= 0 || r.hi[2] < r.lo[2]) return;
  std::size_t nrows = 0;
  const double sum = radial_rows(cx, psi, s, r, sc, &nrows);
  double scale = 1;
  if (!stamp_scale(cx.grid_norm, sum, cx.dV, scale)) {
    cx.empty = true;
    return;
  }
  double q[12];
  atom_channels(cx.in, cx.epot, a, q, nc);
  if (inside_grid(r, n)) {  // no wrapping or clipping: direct offsets
    for (std::size_t ri = 0; ri < nrows; ++ri) {
      const StampScratch::Row& row = sc.rows[ri];
      const long gi = r.lo[0] + row.ii;
      if (gi < s0 || gi >= s1) continue;
      const std::size_t off = static_cast<std::size_t>(((gi * n[1] + r.lo[1] + row.jj) * n[2] + row.k0) * nch);
      add_row_fast(&cx.acc[off], &sc.wbuf[row.off], row.len, scale, q, nc, nch);
      my += static_cast<std::uint64_t>(row.nz);
    }
    return;
  }
  for (std::size_t ri = 0; ri < nrows; ++ri) {
    const StampScratch::Row& row = sc.rows[ri];
    const long gi = axis_index(r.lo[0] + row.ii, n[0], b.periodic[0]);
    if (gi < s0 || gi >= s1) continue;
    const long gj = axis_index(r.lo[1] + row.jj, n[1], b.periodic[1]);
    if (gj < 0) continue;
    const std::size_t base = static_cast<std::size_t>((gi * n[1] + gj) * n[2]);
    const double* wr = &sc.wbuf[row.off];
    if (b.periodic[2]) {
      long gk = imod(row.k0, n[2]), u = 0;
      while (u < row.len) {  // contiguous segments between wraps
        const long seg = std::min(row.len - u, static_cast<long>(n[2]) - gk);
        my += add_row(&cx.acc[(base + static_cast<std::size_t>(gk)) * nch], wr + u, seg, scale, q, nc, nch);
        u += seg;
        gk = 0;
      }
    } else {
      const long u0 = std::max(0L, -row.k0), u1 = std::min(row.len, static_cast<long>(n[2]) - row.k0);
      if (u1 > u0)
        my +=
            add_row(&cx.acc[(base + static_cast<std::size_t>(row.k0 + u0)) * nch], wr + u0, u1 - u0, scale, q, nc, nch);
    }
  }
}

// Strategy 4, orthogonal box and cell kernel (separable): along each axis the lattice indices
// inside the half-open cell form one interval [a_k, b_k]; every stamp has weight 1/V. A cell of
// the grid spacing is a histogram (one point per atom).
void stamp_cell(const AtomStampContext& cx, std::size_t a, const Eigen::Vector3d& s, const Range3& r, long s0, long s1,
                std::uint64_t& my) {
  const auto& n = cx.n;
  const auto& b = cx.b;
  const auto& h3 = cx.h3;
  const auto& Lh = cx.Lh;
  const int nc = cx.nc, nch = cx.nch;
  const double o3[3] = {s[0] * n[0] - 0.5, s[1] * n[1] - 0.5, s[2] * n[2] - 0.5};
  long ia[3], ib[3];
  std::size_t cnt = 1;
  for (int k = 0; k < 3; ++k) {
    auto in_cell = [&](long i) {
      const double d = (static_cast<double>(i) - o3[k]) * h3[k];
      return d >= -Lh[k] && d < Lh[k];
    };
    ia[k] = r.lo[k];
    ib[k] = r.hi[k];
    while (ia[k] <= ib[k] && !in_cell(ia[k])) ++ia[k];
    while (ib[k] >= ia[k] && !in_cell(ib[k])) --ib[k];
    cnt *= ib[k] >= ia[k] ? static_cast<std::size_t>(ib[k] - ia[k] + 1) : 0;
  }
  const double iV = cx.iVc;
  double sum = 0;
  for (std::size_t p = 0; p < cnt; ++p) sum += iV;
  double scale = 1;
  if (!stamp_scale(cx.grid_norm, sum, cx.dV, scale)) {
    cx.empty = true;
    return;
  }
  double q[12];
  atom_channels(cx.in, cx.epot, a, q, nc);
  const double ws = iV * scale;
  const bool direct = ia[0] >= 0 && ia[1] >= 0 && ia[2] >= 0 && ib[0] < n[0] && ib[1] < n[1] && ib[2] < n[2];
  for (long i = ia[0]; i <= ib[0]; ++i) {
    const long gi = direct ? i : axis_index(i, n[0], b.periodic[0]);
    if (gi < s0 || gi >= s1) continue;
    for (long j = ia[1]; j <= ib[1]; ++j) {
      const long gj = direct ? j : axis_index(j, n[1], b.periodic[1]);
      if (gj < 0) continue;
      const std::size_t base = static_cast<std::size_t>((gi * n[1] + gj) * n[2]);
      for (long k = ia[2]; k <= ib[2]; ++k) {
        const long gk = direct ? k : axis_index(k, n[2], b.periodic[2]);
        if (gk < 0) continue;
        double* o = &cx.acc[(base + static_cast<std::size_t>(gk)) * nch];
        if (nc == 2) {
          o[0] += ws * q[0];
          o[1] += ws;
        } else {
          for (int ch = 0; ch < nc; ++ch) o[ch] += ws * q[ch];
        }
        ++my;
      }
    }
  }
}

// Strategy 5, any kernel on any box: psi at every grid point of range r (gather_stamp), the
// nonzero weights added point by point.
template <class Psi>
void stamp_general(const AtomStampContext& cx, const Psi& psi, std::size_t a, const Eigen::Vector3d& s, const Range3& r,
                   long s0, long s1, StampScratch& sc, std::uint64_t& my) {
  const double sum = gather_stamp(
      r, cx.n, cx.b.periodic, cx.H, s, [&](const Eigen::Vector3d& y) { return psi(y); }, sc.w, sc.idx);
  double scale = 1;
  if (!stamp_scale(cx.grid_norm, sum, cx.dV, scale)) {
    cx.empty = true;
    return;
  }
  const int nc = cx.nc;
  double q[12];
  atom_channels(cx.in, cx.epot, a, q, nc);
  for (std::size_t p = 0; p < sc.w.size(); ++p) {
    if (sc.idx[p] < 0) continue;
    const long gi = sc.idx[p] / cx.plane;
    if (gi < s0 || gi >= s1) continue;
    ++my;
    double* o = &cx.acc[static_cast<std::size_t>(sc.idx[p]) * cx.nch];
    const double ws = sc.w[p] * scale;
    for (int ch = 0; ch < nc; ++ch) o[ch] += ws * q[ch];
  }
}

// The binned strategies on cx.T threads: atoms binned (sorted) by grid row for every kernel, the
// histogram too, so the accumulator is visited in nearly ascending address order whatever the
// atom order of the input (tried: unsorted atom order was no faster on the lattice-ordered
// benchmark trajectory and cannot be on shuffled ones). Thread t writes the grid rows of its slab
// only, from the atoms of the rows near it. Returns the stamps.
template <class Psi, class Bins>
std::uint64_t stamp_binned(const AtomStampContext& cx, const Psi& psi, const Bins& bins) {
  const auto& n = cx.n;
  std::atomic<std::uint64_t> stamps{0};
#pragma omp parallel num_threads(cx.T)
  {
    const int t = omp_get_thread_num();
    const auto [s0, s1] = slab_of(t, cx.T, n[0]);
    std::vector<char> near;
    rows_near_slab(s0, s1, cx.margin, cx.b.periodic[0], n[0], near);
    StampScratch sc;
    sc.w.reserve(4096);
    sc.idx.reserve(4096);
    std::uint64_t my = 0;
    for (int rb = 0; rb < n[0]; ++rb) {
      if (!near[static_cast<std::size_t>(rb)]) continue;
      for (std::size_t oa = bins.row[rb]; oa < bins.row[rb + 1]; ++oa) {
        const std::size_t a = bins.atom[oa];
        const Eigen::Vector3d& s = bins.s[oa];
        if (cx.hist) {
          stamp_histogram_atom(cx, a, s, s0, s1, my);
          continue;
        }
        const Range3 r = index_range(s - cx.reach, s + cx.reach, n);
        if (!range_touches(r.lo, r.hi, cx.b.periodic[0], n[0], s0, s1)) continue;
        if (cx.ortho && cx.radial)
          stamp_radial(cx, psi, a, s, r, s0, s1, sc, my);
        else if (cx.ortho)
          stamp_cell(cx, a, s, r, s0, s1, my);
        else
          stamp_general(cx, psi, a, s, r, s0, s1, sc, my);
      }
    }
    stamps += my;
  }
  return stamps;
}
}  // namespace

int FieldComputer::atom_threads(const FrameInput& in) const {
  if (!sampling_.is_grid()) return threads_;
  return atom_stamp_threads(threads_, sampling_.shape, frac_reach(kernel_, in.box->h().inverse()), in.x->size() / 3);
}

void FieldComputer::stamp_atoms_grid(const FrameInput& in, const std::vector<double>& epot, std::vector<double>& acc,
                                     int nch, Counters* c) const {
  const AtomStampContext cx(kernel_, sampling_, norm_, threads_, in, epot, acc, nch);
  std::uint64_t stamps = 0;
  if (cx.serial_histogram()) {
    stamps = stamp_histogram_serial(cx);
  } else {
    bin_atoms(*in.x, cx.Hi, cx.lo, cx.b.periodic, cx.n, cx.T, bins_);
    with_psi(kernel_, [&](auto psi) { stamps = stamp_binned(cx, psi, bins_); });
  }
  // An atom without a grid point in its support is an error.
  if (cx.empty)
    throw Error("density: an atom's kernel support contains no grid point; refine the grid or enlarge the kernel");
  if (c) c->atom_stamps += stamps;
}

void FieldComputer::stamp_bonds_grid(const FrameInput& in, const std::vector<double>& d,
                                     const std::vector<std::size_t>& owner, const std::vector<double>& coef,
                                     std::vector<double>& acc, int nch, Counters* c) const {
  with_bond(kernel_, [&](auto bondf) {
    const Box& b = *in.box;
    const Eigen::Matrix3d H = b.h(), Hi = H.inverse();
    const Eigen::Vector3d lo(b.lo[0], b.lo[1], b.lo[2]);
    const std::array<int, 3> n = sampling_.shape;
    const std::size_t G = sampling_.size();
    const double dV = std::abs(H.determinant()) / static_cast<double>(G);
    const Eigen::Vector3d reach = frac_reach(kernel_, Hi);
    const std::size_t M = owner.size();
    const bool grid_norm = norm_ == Normalization::grid;
    const long plane = static_cast<long>(n[1]) * n[2];
    const int T = std::max(1, std::min(threads_, n[0]));
    std::atomic<bool> empty{false};
    std::atomic<std::uint64_t> evals{0};
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      const auto [s0, s1] = slab_of(t, T, n[0]);
      std::vector<double> w;
      std::vector<long> idx;
      std::uint64_t my = 0;
      for (std::size_t e = 0; e < M; ++e) {
        const std::size_t a = owner[e];
        const Eigen::Vector3d dd(d[3 * e], d[3 * e + 1], d[3 * e + 2]);
        Eigen::Vector3d s = Hi * (Eigen::Vector3d((*in.x)[3 * a], (*in.x)[3 * a + 1], (*in.x)[3 * a + 2]) - lo);
        for (int k = 0; k < 3; ++k)
          if (b.periodic[k]) s[k] -= std::floor(s[k]);
        const Eigen::Vector3d s2 = s + Hi * dd;
        const Range3 r = index_range(s.cwiseMin(s2) - reach, s.cwiseMax(s2) + reach, n);
        if (!range_touches(r.lo, r.hi, b.periodic[0], n[0], s0, s1)) continue;
        const double sum = gather_stamp(
            r, n, b.periodic, H, s, [&](const Eigen::Vector3d& y) { return bondf(y, dd); }, w, idx);
        double scale = 1;
        if (!stamp_scale(grid_norm, sum, dV, scale)) {
          empty = true;
          continue;
        }
        const double* q = &coef[6 * e];
        for (std::size_t p = 0; p < w.size(); ++p) {
          if (idx[p] < 0) continue;
          const long gi = idx[p] / plane;
          if (gi < s0 || gi >= s1) continue;
          ++my;
          double* o = &acc[static_cast<std::size_t>(idx[p]) * nch + 12];
          const double ws = w[p] * scale;
          for (int ch = 0; ch < 6; ++ch) o[ch] += ws * q[ch];
        }
      }
      evals += my;
    }
    if (empty)
      throw Error("density: a bond's kernel support contains no grid point; refine the grid or enlarge the kernel");
    if (c) c->bond_points += evals;
  });
}

namespace {
// Cell list over fractional coordinates for explicit sampling points: items (atoms or bonds)
// binned by the wrapped fractional position of an anchor; candidates(p) returns, in ascending
// item order, every item whose anchor lies within `reach` (fractional, per axis, periodically
// wrapped) of fractional point p, plus possibly some farther ones (one bin of slack).
class CellList {
 public:
  CellList(const std::vector<Eigen::Vector3d>& anchor, const Eigen::Vector3d& reach, const std::array<bool, 3>& per)
      : reach_(reach), per_(per) {
    for (int k = 0; k < 3; ++k)
      nb_[k] = std::clamp(static_cast<int>(std::floor(1.0 / std::max(reach[k], 1e-300))), 1, 64);
    const std::size_t NB = static_cast<std::size_t>(nb_[0]) * nb_[1] * nb_[2];
    start_.assign(NB + 1, 0);
    std::vector<std::size_t> key(anchor.size());
    for (std::size_t a = 0; a < anchor.size(); ++a) {
      key[a] = bin(anchor[a]);
      ++start_[key[a] + 1];
    }
    for (std::size_t g = 0; g < NB; ++g) start_[g + 1] += start_[g];
    items_.resize(anchor.size());
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t a = 0; a < anchor.size(); ++a) items_[fill[key[a]]++] = a;  // ascending within a bin
  }
  void candidates(const Eigen::Vector3d& p, std::vector<std::size_t>& out) const {
    out.clear();
    std::array<std::vector<int>, 3> ax;
    for (int k = 0; k < 3; ++k) {
      double c = p[k];
      if (per_[k]) c -= std::floor(c);
      const long b0 = static_cast<long>(std::floor((c - reach_[k]) * nb_[k])) - 1;
      const long b1 = static_cast<long>(std::floor((c + reach_[k]) * nb_[k])) + 1;
      if (per_[k] && b1 - b0 + 1 >= nb_[k]) {
        for (int i = 0; i < nb_[k]; ++i) ax[k].push_back(i);
      } else if (per_[k]) {
        for (long i = b0; i <= b1; ++i) ax[k].push_back(imod(i, nb_[k]));
      } else {
        // anchors beyond a non-periodic edge sit in the edge bin: clamp the query likewise
        const long lo = std::clamp(b0, 0L, static_cast<long>(nb_[k] - 1)),
                   hi = std::clamp(b1, 0L, static_cast<long>(nb_[k] - 1));
        for (long i = lo; i <= hi; ++i) ax[k].push_back(static_cast<int>(i));
      }
    }
    for (int i : ax[0])
      for (int j : ax[1])
        for (int k : ax[2]) {
          const std::size_t g = (static_cast<std::size_t>(i) * nb_[1] + j) * nb_[2] + k;
          out.insert(out.end(), items_.begin() + static_cast<long>(start_[g]),
                     items_.begin() + static_cast<long>(start_[g + 1]));
        }
    std::sort(out.begin(), out.end());
  }

 private:
  std::size_t bin(const Eigen::Vector3d& s) const {
    long c[3];
    for (int k = 0; k < 3; ++k) {
      double v = s[k];
      if (per_[k]) v -= std::floor(v);
      c[k] = std::clamp(static_cast<long>(std::floor(v * nb_[k])), 0L, static_cast<long>(nb_[k] - 1));
    }
    return (static_cast<std::size_t>(c[0]) * nb_[1] + c[1]) * nb_[2] + c[2];
  }
  Eigen::Vector3d reach_;
  std::array<bool, 3> per_;
  int nb_[3];
  std::vector<std::size_t> start_, items_;
};
}  // namespace

void FieldComputer::points_atoms(const FrameInput& in, const std::vector<double>& epot, std::vector<double>& acc,
                                 int nch, Counters* c) const {
  const Box& b = *in.box;
  const Eigen::Matrix3d H = b.h(), Hi = H.inverse();
  const Eigen::Vector3d lo(b.lo[0], b.lo[1], b.lo[2]);
  const Eigen::Vector3d reach = frac_reach(kernel_, Hi);
  const std::size_t N = in.x->size() / 3, P = sampling_.size();
  const bool full = in.v != nullptr || !epot.empty();
  const int nc = full ? 12 : 2;
  std::vector<Eigen::Vector3d> sa(N);
  for (std::size_t a = 0; a < N; ++a)
    sa[a] = Hi * (Eigen::Vector3d((*in.x)[3 * a], (*in.x)[3 * a + 1], (*in.x)[3 * a + 2]) - lo);
  const CellList cl(sa, reach, b.periodic);
  std::uint64_t cnt = 0;
#pragma omp parallel num_threads(threads_) reduction(+ : cnt)
  {
    std::vector<std::size_t> cand;
#pragma omp for schedule(dynamic, 8)
    for (std::size_t p = 0; p < P; ++p) {
      double* o = &acc[p * nch];
      cl.candidates(Hi * (sampling_.points[p] - lo), cand);
      for (const std::size_t a : cand) {
        const Eigen::Vector3d ds =
            Hi * (sampling_.points[p] - Eigen::Vector3d((*in.x)[3 * a], (*in.x)[3 * a + 1], (*in.x)[3 * a + 2]));
        std::array<long, 3> nlo{0, 0, 0}, nhi{0, 0, 0};
        for (int k = 0; k < 3; ++k)
          if (b.periodic[k]) {
            nlo[k] = static_cast<long>(std::ceil(ds[k] - reach[k]));
            nhi[k] = static_cast<long>(std::floor(ds[k] + reach[k]));
          }
        for (long i = nlo[0]; i <= nhi[0]; ++i)
          for (long j = nlo[1]; j <= nhi[1]; ++j)
            for (long k = nlo[2]; k <= nhi[2]; ++k) {
              const Eigen::Vector3d y = H * (ds - Eigen::Vector3d(i, j, k));
              ++cnt;
              const double w = kernel_(y);
              if (w == 0) continue;
              double q[12];
              atom_channels(in, epot, a, q);
              for (int ch = 0; ch < nc; ++ch) o[ch] += w * q[ch];
            }
      }
    }
  }
  if (c) c->atom_stamps += cnt;
}

void FieldComputer::points_bonds(const FrameInput& in, const std::vector<double>& d,
                                 const std::vector<std::size_t>& owner, const std::vector<double>& coef,
                                 std::vector<double>& acc, int nch, Counters* c) const {
  const Box& b = *in.box;
  const Eigen::Matrix3d H = b.h(), Hi = H.inverse();
  const Eigen::Vector3d lo(b.lo[0], b.lo[1], b.lo[2]);
  const Eigen::Vector3d reach = frac_reach(kernel_, Hi);
  const std::size_t M = owner.size(), P = sampling_.size();
  // Bonds anchored at their owner atom; the reach grows by the longest bond (fractional, per axis).
  std::vector<Eigen::Vector3d> sa(M);
  Eigen::Vector3d ext = Eigen::Vector3d::Zero();
  for (std::size_t e = 0; e < M; ++e) {
    const std::size_t a = owner[e];
    sa[e] = Hi * (Eigen::Vector3d((*in.x)[3 * a], (*in.x)[3 * a + 1], (*in.x)[3 * a + 2]) - lo);
    ext = ext.cwiseMax((Hi * Eigen::Vector3d(d[3 * e], d[3 * e + 1], d[3 * e + 2])).cwiseAbs());
  }
  const CellList cl(sa, reach + ext, b.periodic);
  std::uint64_t cnt = 0;
#pragma omp parallel num_threads(threads_) reduction(+ : cnt)
  {
    std::vector<std::size_t> cand;
#pragma omp for schedule(dynamic, 8)
    for (std::size_t p = 0; p < P; ++p) {
      double* o = &acc[p * nch + 12];
      cl.candidates(Hi * (sampling_.points[p] - lo), cand);
      for (const std::size_t e : cand) {
        const std::size_t a = owner[e];
        const Eigen::Vector3d dd(d[3 * e], d[3 * e + 1], d[3 * e + 2]);
        const Eigen::Vector3d ds =
            Hi * (sampling_.points[p] - Eigen::Vector3d((*in.x)[3 * a], (*in.x)[3 * a + 1], (*in.x)[3 * a + 2]));
        const Eigen::Vector3d sd = Hi * dd;
        std::array<long, 3> nlo{0, 0, 0}, nhi{0, 0, 0};
        for (int k = 0; k < 3; ++k)
          if (b.periodic[k]) {
            nlo[k] = static_cast<long>(std::ceil(ds[k] - std::max(0.0, sd[k]) - reach[k]));
            nhi[k] = static_cast<long>(std::floor(ds[k] - std::min(0.0, sd[k]) + reach[k]));
          }
        for (long i = nlo[0]; i <= nhi[0]; ++i)
          for (long j = nlo[1]; j <= nhi[1]; ++j)
            for (long k = nlo[2]; k <= nhi[2]; ++k) {
              const Eigen::Vector3d y = H * (ds - Eigen::Vector3d(i, j, k));
              ++cnt;
              const double B = kernel_.bond(y, dd);
              if (B == 0) continue;
              for (int ch = 0; ch < 6; ++ch) o[ch] += B * coef[6 * e + ch];
            }
      }
    }
  }
  if (c) c->bond_points += cnt;
}

std::vector<double> FieldComputer::raw(const FrameInput& in, Counters* counters) const {
  std::vector<double> out;
  raw(in, out, counters);
  return out;
}

int FieldComputer::raw_channels(const FrameInput& in) const { return pot_ ? 18 : in.v ? 12 : 2; }

void FieldComputer::raw(const FrameInput& in, std::vector<double>& out, Counters* counters) const {
  const std::size_t G = sampling_.size();
  const int nch = raw_channels(in);
  scratch_.assign(G * static_cast<std::size_t>(nch), 0.0);
  accumulate(in, scratch_, counters);
  out.resize(G * kRaw);
  for (int ch = 0; ch < kRaw; ++ch) {
    double* dst = &out[static_cast<std::size_t>(ch) * G];
    if (ch >= nch) {
      std::fill(dst, dst + G, 0.0);
      continue;
    }
    for (std::size_t p = 0; p < G; ++p) dst[p] = scratch_[p * nch + ch];
  }
}

void FieldComputer::accumulate(const FrameInput& in, std::vector<double>& acc, Counters* counters) const {
  const std::size_t N = in.x->size() / 3;
  if (in.mass->size() != N || (in.v && in.v->size() != 3 * N))
    throw Error("density: masses/velocities do not match the atom count");
  const std::size_t G = sampling_.size();
  const int nch = raw_channels(in);
  if (acc.size() != G * static_cast<std::size_t>(nch)) acc.assign(G * static_cast<std::size_t>(nch), 0.0);
  std::vector<double> epot, d, coef;
  std::vector<std::size_t> owner;
  if (pot_) {
    const auto nl = potential::build_neighbours(*in.box, *in.x, pot_->cutoff(), pot_->topology());
    const auto ev = potential::evaluate(*pot_, nl, *in.species);
    epot = ev.energy_atom;
    for (std::size_t i = 0; i < N; ++i)
      for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
        if (ev.dedr[e] == 0) continue;
        const Eigen::Vector3d dd(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]);
        const double gr = ev.dedr[e] / dd.norm();
        owner.push_back(i);
        d.insert(d.end(), {dd[0], dd[1], dd[2]});
        coef.insert(coef.end(), {gr * dd[0] * dd[0], gr * dd[1] * dd[1], gr * dd[2] * dd[2], gr * dd[0] * dd[1],
                                 gr * dd[0] * dd[2], gr * dd[1] * dd[2]});
      }
  }
  if (sampling_.is_grid()) {
    stamp_atoms_grid(in, epot, acc, nch, counters);
    if (!owner.empty()) stamp_bonds_grid(in, d, owner, coef, acc, nch, counters);
  } else {
    points_atoms(in, epot, acc, nch, counters);
    if (!owner.empty()) points_bonds(in, d, owner, coef, acc, nch, counters);
  }
}

std::vector<double> FieldComputer::derive(const std::vector<double>& raw) const {
  std::vector<double> f;
  derive(raw, f);
  return f;
}

void FieldComputer::derive(const std::vector<double>& raw, std::vector<double>& f) const {
  f.resize(raw.size() / kRaw * total_components());
  derive_impl(raw, f, false);
}

void FieldComputer::derive_add(const std::vector<double>& raw, std::vector<double>& sum) const {
  if (sum.size() != raw.size() / kRaw * total_components()) throw Error("derive_add: sum has the wrong size");
  derive_impl(raw, sum, true);
}

// The 29 derived components of one point from its 18 raw accumulators (field_defs() order).
void FieldComputer::derive_point(const double r[kRaw], double o[29]) const {
  const double mvv2e = units_.mvv2e, nktv2p = units_.nktv2p, kB = units_.boltz;
  const double rho = r[0], n = r[1];
  o[0] = rho;
  o[1] = n;
  for (int k = 0; k < 3; ++k) o[2 + k] = r[2 + k];
  for (int k = 0; k < 3; ++k) o[5 + k] = rho > 0 ? r[2 + k] / rho : 0.0;
  o[8] = 0.5 * mvv2e * (r[5] + r[6] + r[7]);
  o[9] = r[11];
  // thermal part of sum m v v psi: mvv - p p / rho
  const int pi[6] = {0, 1, 2, 0, 0, 1}, pj[6] = {0, 1, 2, 1, 2, 2};
  double th[6];
  for (int c = 0; c < 6; ++c) th[c] = r[5 + c] - (rho > 0 ? r[2 + pi[c]] * r[2 + pj[c]] / rho : 0.0);
  for (int c = 0; c < 6; ++c) {
    o[10 + c] = r[12 + c] * nktv2p;
    o[16 + c] = -th[c] * mvv2e * nktv2p;
    o[22 + c] = o[10 + c] + o[16 + c];
  }
  o[28] = n > 0 ? mvv2e * (th[0] + th[1] + th[2]) / (3 * kB * n) : 0.0;
}

void FieldComputer::derive_impl(const std::vector<double>& raw, std::vector<double>& f, bool add) const {
  const std::size_t P = raw.size() / kRaw;
  const int C = total_components();
  for (std::size_t p = 0; p < P; ++p) {
    double r[kRaw];
    for (int ch = 0; ch < kRaw; ++ch) r[ch] = raw[ch * P + p];
    double ob[29];
    derive_point(r, ob);
    double* dst = &f[p * C];
    if (add) {
      for (int c = 0; c < C; ++c) dst[c] += ob[c];
    } else {
      for (int c = 0; c < C; ++c) dst[c] = ob[c];
    }
  }
}

int FieldComputer::kept_components(const std::vector<bool>& keep) {
  int n = 0;
  const auto& defs = field_defs();
  for (std::size_t d = 0; d < defs.size(); ++d)
    if (d < keep.size() && keep[d]) n += defs[d].components;
  return n;
}

void FieldComputer::derive_selected(const std::vector<double>& acc, int nch, const std::vector<bool>& keep,
                                    std::vector<double>& out, bool add) const {
  const std::size_t P = sampling_.size();
  if (acc.size() != P * static_cast<std::size_t>(nch)) throw Error("derive_selected: accumulators have the wrong size");
  const int K = kept_components(keep);
  if (add && out.size() != P * static_cast<std::size_t>(K)) throw Error("derive_selected: sum has the wrong size");
  out.resize(P * static_cast<std::size_t>(K));
  // component map: kept component c <- derived component src[c]
  std::vector<int> src;
  {
    int off = 0;
    const auto& defs = field_defs();
    for (std::size_t d = 0; d < defs.size(); ++d) {
      if (d < keep.size() && keep[d])
        for (int c = 0; c < defs[d].components; ++c) src.push_back(off + c);
      off += defs[d].components;
    }
  }
  const bool density_only = std::all_of(src.begin(), src.end(), [](int s) { return s < 2; });
#pragma omp parallel for num_threads(threads_) schedule(static)
  for (std::size_t p = 0; p < P; ++p) {
    double* dst = &out[p * K];
    const double* a = &acc[p * nch];
    double ob[29];
    if (density_only) {
      ob[0] = a[0];
      ob[1] = a[1];
    } else {
      double r[kRaw] = {};
      for (int ch = 0; ch < nch; ++ch) r[ch] = a[ch];
      derive_point(r, ob);
    }
    if (add) {
      for (int c = 0; c < K; ++c) dst[c] += ob[src[c]];
    } else {
      for (int c = 0; c < K; ++c) dst[c] = ob[src[c]];
    }
  }
}

}  // namespace cg::density
