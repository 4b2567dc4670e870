#include "cg/export/pair_table.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/export/output.hpp"
#include "cg/potential/neighbours.hpp"
#include "cg/potential/potential.hpp"

namespace cg::exporter {
namespace {

using body::Body;
using body::FamilyBond;

std::string bond_name(const Body& b, std::size_t i, std::size_t k) {
  return "bond " + std::to_string(b.node_id(i)) + "-" +
         std::to_string(b.node_id(static_cast<std::size_t>(b.partner[k])));
}

// What the bonds of one type pair share, and where they differ most.
struct ClassStats {
  std::size_t entries = 0;
  double wmin = INFINITY, wmax = -INFINITY, smin = INFINITY, smax = -INFINITY;
  double vmin = INFINITY, vmax = -INFINITY, vsum = 0;  // tr(S_b)/3
  double aniso = 0;                                    // max |S_b - tr/3 I|_max
  std::string first;                                   // a bond of the class (messages)
  std::string worst;                                   // the most anisotropic bond
  std::vector<std::array<double, 6>> cov;              // for the isotropic_mean deviation
};

double iso_part(const std::array<double, 6>& c) { return (c[0] + c[1] + c[2]) / 3; }
double deviation(const std::array<double, 6>& c, double s2) {
  double d = 0;
  for (int k = 0; k < 6; ++k) d = std::max(d, std::abs(c[static_cast<std::size_t>(k)] - (k < 3 ? s2 : 0.0)));
  return d;
}

std::map<std::pair<int, int>, ClassStats> classify(const Body& b) {
  std::map<std::pair<int, int>, ClassStats> cls;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const FamilyBond& fb = b.family[static_cast<std::size_t>(b.family_of_bond[k])];
      ClassStats& c = cls[{std::min(fb.ti, fb.tj), std::max(fb.ti, fb.tj)}];
      const double w = b.volume[i] * fb.weight, v = iso_part(fb.cov), a = deviation(fb.cov, v);
      if (c.entries++ == 0) c.first = bond_name(b, i, k);
      c.wmin = std::min(c.wmin, w);
      c.wmax = std::max(c.wmax, w);
      c.smin = std::min(c.smin, fb.scale);
      c.smax = std::max(c.smax, fb.scale);
      c.vmin = std::min(c.vmin, v);
      c.vmax = std::max(c.vmax, v);
      c.vsum += v;
      if (a > c.aniso || c.worst.empty()) {
        c.aniso = std::max(c.aniso, a);
        c.worst = bond_name(b, i, k);
      }
      c.cov.push_back(fb.cov);
    }
  return cls;
}

void check_body(const Body& b) {
  const std::string src = b.source + ": pair table: ";
  if (b.embedded)
    throw Error(src +
                "an EAM body's bonds are linearized multibody force constants, not pair potentials (export "
                "'micromodulus' or 'bonds')");
  if (!b.has_bonds() || b.nbonds() == 0) throw Error(src + "the body has no bonds");
  if (b.potential.empty()) throw Error(src + "the body has no /potential");
  for (const auto f : b.family_of_bond)
    if (f < 0)
      throw Error(src + "the bonds of a " + b.kind + " body are linear sub-bonds, not pair micropotentials " +
                  "(only atomistic pair bodies, whose bonds carry their family bond, have them; export 'micromodulus' "
                  "or 'bonds')");
}

void check_options(const PairTableOptions& o) {
  if (o.points < 2 || o.points > 10000000)
    throw UsageError("points: must be in [2, 1e7] (got " + std::to_string(o.points) + ")");
  if (!(std::isfinite(o.inner) && o.inner >= 0)) throw UsageError("inner: must be a finite length >= 0");
  if (o.interpolation != "spline" && o.interpolation != "linear")
    throw UsageError("interpolation: must be 'spline' or 'linear'");
  if (o.covariance != "exact" && o.covariance != "isotropic_mean")
    throw UsageError("covariance: must be 'exact' or 'isotropic_mean'");
  if (!(o.tolerance >= 0 && o.tolerance < 0.1)) throw UsageError("tolerance: must be in [0, 0.1)");
  if (o.quadrature < 1 || o.quadrature > 40) throw UsageError("quadrature: must be in [1, 40]");
}

// The class's shared weight, scale and variance, or a one-line refusal.
void resolve(const Body& b, const PairTableOptions& o, const ClassStats& c, PairTable& t) {
  const std::string src =
      b.source + ": pair table of types " + std::to_string(t.ti) + "-" + std::to_string(t.tj) + ": ";
  const double tol = o.tolerance;
  if (c.wmax - c.wmin > tol * std::abs(c.wmax))
    throw Error(src + "the bonds' weights V_I c_b differ (" + num(c.wmin) + " to " + num(c.wmax) +
                "): no single pair function");
  if (c.smax - c.smin > tol * std::abs(c.smax))
    throw Error(src + "the bonds' scales s_b differ (" + num(c.smin) + " to " + num(c.smax) +
                "): no single pair function");
  t.weight = c.wmax;
  t.scale = c.smax;
  t.entries = c.entries;
  if (c.vmax <= 0) return;  // T = 0
  if (o.covariance == "exact") {
    if (c.aniso > tol * c.vmax)
      throw Error(src + c.worst + ": covariance S_b is not isotropic (max |S_b - s^2 I| = " + num(c.aniso) +
                  " for s^2 = " + num(c.vmax) +
                  "): Phi_b is not a function of distance alone; covariance = \"isotropic_mean\" projects it");
    if (c.vmax - c.vmin > tol * c.vmax)
      throw Error(src + "the bonds' variances s^2 differ (" + num(c.vmin) + " to " + num(c.vmax) +
                  "): no single pair function; covariance = \"isotropic_mean\" takes their mean");
    t.variance = c.vmax;
    return;
  }
  t.variance = c.vsum / static_cast<double>(c.entries);
  for (const auto& cov : c.cov)
    t.covariance_deviation = std::max(t.covariance_deviation, deviation(cov, t.variance) / t.variance);
}

// Rows of one table: r uniform in r^2 as LAMMPS computes them from (lo, hi), E and -dE/dr from
// the bond-aligned rule; the last row takes the limit from below (a potential cut at hi).
void tabulate(const body::BondEvaluator& ev, const PairTableOptions& o, double lo, double hi, PairTable& t) {
  FamilyBond fb;
  fb.ti = t.ti;
  fb.tj = t.tj;
  fb.scale = t.scale;
  body::BondEvaluator::Axes ax;
  if (t.variance > 0) {
    ax.n = 3;
    for (int d = 0; d < 3; ++d) ax.v[static_cast<std::size_t>(d)] = std::sqrt(t.variance) * Eigen::Vector3d::Unit(d);
  }
  const auto n = static_cast<std::size_t>(o.points);
  t.lo = lo;
  t.hi = hi;
  t.r.resize(n);
  t.e.resize(n);
  t.f.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double r = std::sqrt(lo * lo + (hi * hi - lo * lo) * static_cast<double>(i) / static_cast<double>(n - 1));
    if (i == 0) r = lo;
    if (i + 1 == n) r = hi;
    const double re = i + 1 == n ? std::nextafter(hi, 0.0) : r;
    Eigen::Vector3d g;
    const double phi = ev.energy(fb, ax, Eigen::Vector3d(re, 0, 0), &g);
    t.r[i] = r;
    t.e[i] = t.weight * phi;
    t.f[i] = -t.weight * g[0];
    if (!std::isfinite(t.e[i]) || !std::isfinite(t.f[i]))
      throw Error("pair table " + t.keyword + ": E(r) is not finite at r = " + num(r) + " (raise 'inner')");
  }
}

// LAMMPS applies a table to every pair of its type pair closer than its r_hi; the body's bonds
// must be exactly those pairs (cg-body's are: every pair within the horizon).
void check_pairs(const Body& b, const PairTables& t) {
  auto hi = [&](int ti, int tj) {
    for (const auto& p : t.tables)
      if (p.ti == std::min(ti, tj) && p.tj == std::max(ti, tj)) return p.hi;
    return 0.0;
  };
  Box box = b.box;
  for (int d = b.dimension; d < 3; ++d) box.periodic[static_cast<std::size_t>(d)] = false;
  const auto nl = potential::build_neighbours(box, b.x, t.cutoff);
  std::size_t pairs = 0, entries = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      const double r = Eigen::Vector3d(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]).norm();
      if (r < hi(b.type(i), b.type(static_cast<std::size_t>(nl.j[e])))) ++pairs;
    }
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const double r = Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm();
      if (r < hi(b.type(i), b.type(static_cast<std::size_t>(b.partner[k])))) ++entries;
    }
  if (entries != 2 * pairs)
    throw Error(b.source + ": pair table: the body's bonds are not every pair within the table's cutoff (" +
                std::to_string(pairs) + " pairs, " + std::to_string(entries) +
                " bond entries; a pair style would act on every pair)");
}

}  // namespace

PairTables pair_tables(const Body& b, const PairTableOptions& opt) {
  check_options(opt);
  check_body(b);
  const auto pot = potential::make_potential_from_toml(b.potential, b.source + ": /potential");
  if (pot->topology() == potential::Topology::chain)
    throw Error(b.source + ": pair table: the potential '" + pot->style() +
                "' bonds chain neighbours only, which a pair style (every pair within the cutoff) cannot express; "
                "export 'bonds'");
  if (!(std::isfinite(b.horizon) && b.horizon > 0))
    throw Error(b.source + ": pair table: the body's horizon " + num(b.horizon) + " is not a positive length");
  const body::BondEvaluator ev(b.potential, opt.quadrature);
  double shortest = INFINITY;
  for (std::size_t k = 0; k < b.nbonds(); ++k)
    shortest = std::min(shortest, Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm());
  PairTables out;
  out.units = b.units;
  out.points = opt.points;
  out.interpolation = opt.interpolation;
  out.inner = opt.inner > 0 ? opt.inner : 0.5 * shortest;
  for (const auto t : b.species) out.ntypes = std::max(out.ntypes, static_cast<int>(t));
  const auto cls = classify(b);
  for (int ti = 1; ti <= out.ntypes; ++ti)
    for (int tj = ti; tj <= out.ntypes; ++tj) {
      PairTable t;
      t.ti = ti;
      t.tj = tj;
      t.keyword = "PAIR_" + std::to_string(ti) + "_" + std::to_string(tj);
      const auto it = cls.find({ti, tj});
      if (it != cls.end()) resolve(b, opt, it->second, t);  // else: no bonds; the pair potential itself
      // Phi(s r) vanishes beyond cutoff / s at T = 0; the body's bonds end at the horizon.
      double hi = b.horizon;
      if (t.variance == 0 && std::isfinite(pot->cutoff())) hi = std::min(hi, pot->cutoff() / t.scale);
      if (!(out.inner < hi))
        throw UsageError("inner: " + num(out.inner) + " must be below the table's end " + num(hi) + " (types " +
                         std::to_string(ti) + "-" + std::to_string(tj) + ")");
      tabulate(ev, opt, out.inner, hi, t);
      out.cutoff = std::max(out.cutoff, hi);
      out.tables.push_back(std::move(t));
    }
  check_pairs(b, out);
  return out;
}

std::string PairTables::commands(const std::string& file) const {
  std::ostringstream o;
  o << "pair_style table " << interpolation << ' ' << points << '\n';
  for (const auto& t : tables)
    o << "pair_coeff " << t.ti << ' ' << t.tj << ' ' << file << ' ' << t.keyword << ' ' << num(t.hi) << '\n';
  return o.str();
}

void write_pair_tables(std::ostream& o, const PairTables& t, const std::string& header) {
  o << header;
  o << "# LAMMPS pair_style table file, units " << t.units << ": columns index, r, E(r), F(r) = -dE/dr\n";
  o << "# use with:\n";
  std::istringstream cmds(t.commands("<this file>"));
  for (std::string line; std::getline(cmds, line);) o << "#   " << line << '\n';
  for (const auto& p : t.tables) {
    o << "# " << p.keyword << ": " << p.entries << " bond entries, weight V_I c_b " << num(p.weight) << ", scale "
      << num(p.scale) << ", relative-position variance s^2 " << num(p.variance);
    if (p.covariance_deviation > 0)
      o << " (isotropic mean; max |S_b - s^2 I| / s^2 = " << num(p.covariance_deviation) << ")";
    if (p.entries == 0) o << " (no bonds of this type pair in the body: the pair potential itself)";
    o << '\n';
  }
  for (const auto& p : t.tables) {
    o << '\n' << p.keyword << "\nN " << p.r.size() << " RSQ " << num(p.lo) << ' ' << num(p.hi) << "\n\n";
    for (std::size_t i = 0; i < p.r.size(); ++i)
      o << i + 1 << ' ' << num(p.r[i]) << ' ' << num(p.e[i]) << ' ' << num(p.f[i]) << '\n';
  }
}

}  // namespace cg::exporter
