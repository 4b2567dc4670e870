#include "cg/export/micromodulus.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/export/output.hpp"

namespace cg::exporter {
namespace {

using body::Body;

void check(const Body& b, double tol) {
  if (!b.has_bonds() || b.nbonds() == 0) throw Error(b.source + ": micromodulus table: the body has no bonds");
  if (!(tol >= 0 && tol < 0.1)) throw UsageError("tolerance: must be in [0, 0.1)");
}

// Quantizes v on a grid of step tol * scale (scale: the largest magnitude of the quantity).
std::int64_t quantum(double v, double scale, double tol) {
  if (scale == 0) return 0;
  if (tol == 0) {
    std::int64_t bits = 0;
    static_assert(sizeof bits == sizeof v);
    std::memcpy(&bits, &v, sizeof v);
    return bits;
  }
  return std::llround(v / (tol * scale));
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (const double x : v) m = std::max(m, std::abs(x));
  return m;
}

std::string units_line(const Body& b) {
  const int d = b.dimension;
  return "# units " + b.units + " (dimension " + std::to_string(d) + "): volume L^" + std::to_string(d) +
         ", xi L, c E/L^" + std::to_string(2 * d + 1) + ", C E/L^" + std::to_string(2 * d + 2) + ", f0 E/L^" +
         std::to_string(2 * d + 1) + "\n";
}

}  // namespace

double central_micromodulus(const Body& b, std::size_t k) {
  const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
  const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * k]);
  return z.dot(C * z) / z.norm();
}

std::vector<MicromodulusClass> micromodulus_classes(const Body& b, double tol) {
  check(b, tol);
  const std::size_t nnz = b.nbonds();
  const double sz = max_abs(b.zeta), sc = max_abs(b.C), sf = max_abs(b.f0), sv = max_abs(b.volume);
  struct Entry {
    std::array<std::int64_t, 17> key;
    std::size_t i, k;
  };
  std::vector<Entry> e(nnz);
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      auto& q = e[k];
      q.i = i;
      q.k = k;
      const auto j = static_cast<std::size_t>(b.partner[k]);
      q.key[0] = quantum(b.volume[i], sv, tol);
      q.key[1] = quantum(b.volume[j], sv, tol);
      for (std::size_t c = 0; c < 3; ++c) q.key[2 + c] = quantum(b.zeta[3 * k + c], sz, tol);
      for (std::size_t c = 0; c < 9; ++c) q.key[5 + c] = quantum(b.C[9 * k + c], sc, tol);
      for (std::size_t c = 0; c < 3; ++c) q.key[14 + c] = quantum(b.f0[3 * k + c], sf, tol);
    }
  std::sort(e.begin(), e.end(),
            [](const Entry& a, const Entry& z) { return a.key != z.key ? a.key < z.key : a.k < z.k; });
  std::vector<MicromodulusClass> rows;
  static constexpr std::size_t kSym[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  for (std::size_t a = 0; a < e.size();) {
    std::size_t z = a;
    MicromodulusClass r;
    while (z < e.size() && e[z].key == e[a].key) {
      const std::size_t k = e[z].k, i = e[z].i;
      r.vi += b.volume[i];
      r.vj += b.volume[static_cast<std::size_t>(b.partner[k])];
      for (std::size_t c = 0; c < 3; ++c) r.xi[c] += b.zeta[3 * k + c];
      for (std::size_t c = 0; c < 6; ++c)
        r.C[c] += 0.5 * (b.C[9 * k + 3 * kSym[c][0] + kSym[c][1]] + b.C[9 * k + 3 * kSym[c][1] + kSym[c][0]]);
      for (std::size_t c = 0; c < 3; ++c) r.f0[c] += b.f0[3 * k + c];
      ++z;
    }
    r.count = z - a;
    const double n = static_cast<double>(r.count);
    r.vi /= n;
    r.vj /= n;
    for (auto& v : r.xi) v /= n;
    for (auto& v : r.C) v /= n;
    for (auto& v : r.f0) v /= n;
    const Eigen::Vector3d x(r.xi[0], r.xi[1], r.xi[2]);
    r.length = x.norm();
    const Eigen::Matrix3d C = body::sym_from6(r.C);
    r.c = x.dot(C * x) / r.length;
    rows.push_back(r);
    a = z;
  }
  return rows;
}

std::vector<MicromodulusShell> micromodulus_shells(const Body& b, double tol) {
  check(b, tol);
  const std::size_t nnz = b.nbonds();
  std::vector<double> len(nnz);
  for (std::size_t k = 0; k < nnz; ++k)
    len[k] = Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm();
  const double lmax = max_abs(len);
  std::vector<std::size_t> node(nnz);
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k)
      node[k] = i;
  std::vector<std::size_t> order(nnz);
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](std::size_t k) { return quantum(len[k], lmax, tol); };
  std::sort(order.begin(), order.end(),
            [&](std::size_t p, std::size_t q) { return key(p) != key(q) ? key(p) < key(q) : p < q; });
  std::vector<MicromodulusShell> rows;
  for (std::size_t a = 0; a < nnz;) {
    MicromodulusShell s;
    s.c_min = INFINITY;
    s.c_max = -INFINITY;
    double lsum = 0, csum = 0;
    std::size_t z = a;
    for (; z < nnz && key(order[z]) == key(order[a]); ++z) {
      const std::size_t k = order[z];
      const double vv = b.volume[node[k]] * b.volume[static_cast<std::size_t>(b.partner[k])];
      const double c = central_micromodulus(b, k);
      lsum += len[k];
      s.vv += vv;
      csum += vv * c;
      s.c_min = std::min(s.c_min, c);
      s.c_max = std::max(s.c_max, c);
    }
    s.count = z - a;
    s.length = lsum / static_cast<double>(s.count);
    s.c_mean = csum / s.vv;
    rows.push_back(s);
    a = z;
  }
  return rows;
}

void write_micromodulus_classes(std::ostream& o, const Body& b, const std::vector<MicromodulusClass>& rows,
                                const std::string& header) {
  o << header << "# micromodulus classes of " << b.source << " (" << b.kind << ", " << b.nbonds() << " bond entries, "
    << rows.size() << " classes)\n"
    << units_line(b);
  o << "class,count,volume_i,volume_j,xi_x,xi_y,xi_z,length,c,C_xx,C_yy,C_zz,C_xy,C_xz,C_yz,f0_x,f0_y,f0_z\n";
  for (std::size_t q = 0; q < rows.size(); ++q) {
    const auto& r = rows[q];
    o << q + 1 << ',' << r.count << ',' << num(r.vi) << ',' << num(r.vj);
    for (const double v : r.xi) o << ',' << num(v);
    o << ',' << num(r.length) << ',' << num(r.c);
    for (const double v : r.C) o << ',' << num(v);
    for (const double v : r.f0) o << ',' << num(v);
    o << '\n';
  }
}

void write_micromodulus_shells(std::ostream& o, const Body& b, const std::vector<MicromodulusShell>& rows,
                               const std::string& header) {
  o << header << "# radial micromodulus shells of " << b.source << " (" << b.kind << ", " << b.nbonds()
    << " bond entries, " << rows.size() << " shells; c averaged with weights V_I V_J)\n"
    << units_line(b);
  o << "shell,length,count,vv,c_mean,c_min,c_max\n";
  for (std::size_t q = 0; q < rows.size(); ++q) {
    const auto& r = rows[q];
    o << q + 1 << ',' << num(r.length) << ',' << r.count << ',' << num(r.vv) << ',' << num(r.c_mean) << ','
      << num(r.c_min) << ',' << num(r.c_max) << '\n';
  }
}

}  // namespace cg::exporter
