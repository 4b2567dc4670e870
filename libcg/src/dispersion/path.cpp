#include "cg/dispersion/path.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::dispersion {
namespace {
using V = Eigen::Vector3d;
constexpr double kTwoPi = 2 * std::numbers::pi;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}
}  // namespace

const std::vector<SymmetryPoint>& named_points(const std::string& lattice) {
  static const std::map<std::string, std::vector<SymmetryPoint>> table = {
      {"sc", {{"G", V(0, 0, 0)}, {"X", V(0.5, 0, 0)}, {"M", V(0.5, 0.5, 0)}, {"R", V(0.5, 0.5, 0.5)}}},
      {"bcc", {{"G", V(0, 0, 0)}, {"H", V(1, 0, 0)}, {"N", V(0.5, 0.5, 0)}, {"P", V(0.5, 0.5, 0.5)}}},
      {"fcc",
       {{"G", V(0, 0, 0)},
        {"X", V(1, 0, 0)},
        {"W", V(1, 0.5, 0)},
        {"K", V(0.75, 0.75, 0)},
        {"L", V(0.5, 0.5, 0.5)},
        {"U", V(1, 0.25, 0.25)}}},
      {"chain", {{"G", V(0, 0, 0)}, {"X", V(0.5, 0, 0)}}},
  };
  const auto it = table.find(lattice);
  if (it == table.end())
    throw UsageError("path.lattice: unknown lattice '" + lattice + "' (named points exist for sc, bcc, fcc, chain)");
  return it->second;
}

bool is_named_lattice(const std::string& lattice) {
  return lattice == "sc" || lattice == "bcc" || lattice == "fcc" || lattice == "chain";
}

std::string default_path(const std::string& lattice) {
  if (lattice == "sc") return "G-X-M-G-R-X|M-R";
  if (lattice == "bcc") return "G-H-N-G-P-H|P-N";
  if (lattice == "fcc") return "G-X-W-K-G-L-U-W-L-K|U-X";
  if (lattice == "chain") return "G-X";
  throw UsageError("path.path: required for lattice '" + lattice + "' (no default path)");
}

BrillouinPath::BrillouinPath(const PathSpec& s) : lattice_(s.lattice), a_(s.a) {
  const bool named = is_named_lattice(s.lattice);
  if (!named && s.lattice != "custom")
    throw UsageError(s.where + ".lattice: unknown lattice '" + s.lattice + "' (sc, bcc, fcc, chain or custom)");
  if (named && !(s.a > 0 && std::isfinite(s.a)))
    throw UsageError(s.where + ".a: the conventional lattice constant must be positive and finite");
  cell_ = s.cell.isZero() ? Eigen::Matrix3d(s.a * Eigen::Matrix3d::Identity()) : s.cell;
  if (!cell_.allFinite() || std::abs(cell_.determinant()) < 1e-300)
    throw UsageError(s.where + ".cell: singular or non-finite cell");
  const Eigen::Matrix3d recip = kTwoPi * cell_.inverse().transpose();  // columns b_j
  std::map<std::string, V> pts;
  if (named)
    for (const auto& p : named_points(s.lattice)) pts[p.label] = (kTwoPi / s.a) * p.reduced;
  for (const auto& [label, v] : s.points) {
    if (!v.allFinite()) throw UsageError(s.where + ".points." + label + ": non-finite coordinates");
    pts[label] = s.coordinates == "cartesian" ? v : Eigen::Vector3d(recip * v);
  }
  text_ = s.path.empty() ? default_path(s.lattice) : s.path;
  double k = 0;
  for (const auto& line : split(text_, '|')) {
    const auto labels = split(line, '-');
    if (labels.size() < 2) throw UsageError(s.where + ".path: '" + line + "' needs at least two points joined by '-'");
    for (const auto& l : labels)
      if (!pts.count(l))
        throw UsageError(s.where + ".path: unknown point '" + l + "'" + (named ? " for " + s.lattice : ""));
    for (std::size_t i = 0; i + 1 < labels.size(); ++i) {
      PathSegment g{labels[i], labels[i + 1], pts[labels[i]], pts[labels[i + 1]], k, i == 0};
      if (g.length() <= 0) throw UsageError(s.where + ".path: segment " + g.name() + " has zero length");
      k += g.length();
      segments_.push_back(g);
    }
  }
}

double BrillouinPath::length() const {
  return segments_.empty() ? 0.0 : segments_.back().k0 + segments_.back().length();
}

Eigen::Vector3d BrillouinPath::reduced(const Eigen::Vector3d& q) const { return cell_.transpose() * q / kTwoPi; }

KPoint BrillouinPath::at(int s, double t) const {
  const auto& g = segments_[static_cast<std::size_t>(s)];
  KPoint p;
  p.q = g.qa + t * (g.qb - g.qa);
  p.k = g.k0 + t * g.length();
  p.segment = s;
  p.t = t;
  if (t == 0) p.label = g.from;
  if (t == 1) p.label = g.to;
  return p;
}

std::vector<KPoint> BrillouinPath::sample(int n) const {
  const int ns = static_cast<int>(segments_.size());
  if (n < 2 * ns)
    throw UsageError("path.points: " + std::to_string(n) + " points are fewer than 2 per segment (" +
                     std::to_string(ns) + " segments)");
  // Largest remainder share of the n points by length, at least 2 per segment.
  std::vector<int> cnt(static_cast<std::size_t>(ns), 2);
  int left = n - 2 * ns;
  std::vector<double> want(static_cast<std::size_t>(ns));
  for (int s = 0; s < ns; ++s)
    want[static_cast<std::size_t>(s)] = left * segments_[static_cast<std::size_t>(s)].length() / length();
  for (int s = 0; s < ns; ++s) {
    const int w = static_cast<int>(std::floor(want[static_cast<std::size_t>(s)]));
    cnt[static_cast<std::size_t>(s)] += w;
    want[static_cast<std::size_t>(s)] -= w;
    left -= w;
  }
  std::vector<int> order(static_cast<std::size_t>(ns));
  for (int s = 0; s < ns; ++s) order[static_cast<std::size_t>(s)] = s;
  std::stable_sort(order.begin(), order.end(),
                   [&](int x, int y) { return want[static_cast<std::size_t>(x)] > want[static_cast<std::size_t>(y)]; });
  for (int i = 0; i < left; ++i) ++cnt[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
  std::vector<KPoint> out;
  out.reserve(static_cast<std::size_t>(n));
  for (int s = 0; s < ns; ++s) {
    const int m = cnt[static_cast<std::size_t>(s)];
    for (int i = 0; i < m; ++i) out.push_back(at(s, i == m - 1 ? 1.0 : static_cast<double>(i) / (m - 1)));
  }
  return out;
}

std::vector<KPoint> BrillouinPath::commensurate(const Eigen::Matrix3d& h, int dimension) const {
  std::vector<KPoint> out;
  const double tol = 1e-9;
  for (int s = 0; s < static_cast<int>(segments_.size()); ++s) {
    const auto& g = segments_[static_cast<std::size_t>(s)];
    // n_j(t) = h_j . q(t) / 2 pi = a_j + t s_j must be integers for j < dimension.
    Eigen::Vector3d a0 = h.transpose() * g.qa / kTwoPi, sl = h.transpose() * (g.qb - g.qa) / kTwoPi;
    int jmax = 0;
    for (int j = 1; j < dimension; ++j)
      if (std::abs(sl[j]) > std::abs(sl[jmax])) jmax = j;
    std::vector<double> ts;
    if (std::abs(sl[jmax]) < tol) continue;
    const double lo = std::min(a0[jmax], a0[jmax] + sl[jmax]), hi = std::max(a0[jmax], a0[jmax] + sl[jmax]);
    for (double m = std::ceil(lo - tol); m <= hi + tol; m += 1) {
      double t = (m - a0[jmax]) / sl[jmax];
      if (std::abs(t) < tol) t = 0;
      if (std::abs(t - 1) < tol) t = 1;
      if (t < 0 || t > 1) continue;
      bool ok = true;
      for (int j = 0; j < dimension; ++j) {
        const double v = a0[j] + t * sl[j];
        if (std::abs(v - std::round(v)) > 1e-7) ok = false;
      }
      if (ok) ts.push_back(t);
    }
    std::sort(ts.begin(), ts.end());
    for (double t : ts) out.push_back(at(s, t));
  }
  return out;
}

std::vector<std::pair<std::string, double>> BrillouinPath::ticks() const {
  std::vector<std::pair<std::string, double>> out;
  for (std::size_t s = 0; s < segments_.size(); ++s) {
    const auto& g = segments_[s];
    if (g.new_line) {
      if (!out.empty())
        out.back().first += "|" + g.from;
      else
        out.emplace_back(g.from, g.k0);
    }
    out.emplace_back(g.to, g.k0 + g.length());
  }
  return out;
}

}  // namespace cg::dispersion
