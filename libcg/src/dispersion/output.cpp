#include "cg/dispersion/output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/io/hdf5.hpp"

namespace cg::dispersion {
namespace {
constexpr double kTwoPi = 2 * std::numbers::pi;

std::string g(double v, int prec = 16) {
  if (std::isnan(v)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

std::vector<double> sorted_at(const Curve& c, std::size_t p) {
  std::vector<double> w(c.omega.begin() + static_cast<std::ptrdiff_t>(p * c.nbranch),
                        c.omega.begin() + static_cast<std::ptrdiff_t>((p + 1) * c.nbranch));
  std::sort(w.begin(), w.end());
  return w;
}

// Reference bands (sorted) interpolated at point s of another source; empty when not covered.
std::vector<double> reference_at(const Curve& ref, const KPoint& s) {
  long lo = -1, hi = -1;
  for (std::size_t p = 0; p < ref.points.size(); ++p) {
    const auto& r = ref.points[p];
    if (r.segment != s.segment) continue;
    if (std::abs(r.t - s.t) < 1e-9) return sorted_at(ref, p);
    if (r.t < s.t && (lo < 0 || r.t > ref.points[static_cast<std::size_t>(lo)].t)) lo = static_cast<long>(p);
    if (r.t > s.t && (hi < 0 || r.t < ref.points[static_cast<std::size_t>(hi)].t)) hi = static_cast<long>(p);
  }
  if (lo < 0 || hi < 0) return {};
  const auto& a = ref.points[static_cast<std::size_t>(lo)];
  const auto& b = ref.points[static_cast<std::size_t>(hi)];
  const double f = (s.t - a.t) / (b.t - a.t);
  const auto wa = sorted_at(ref, static_cast<std::size_t>(lo)), wb = sorted_at(ref, static_cast<std::size_t>(hi));
  std::vector<double> w(wa.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = (1 - f) * wa[i] + f * wb[i];
  return w;
}

std::string yaml_label(const std::string& l) { return l == "G" ? "$\\Gamma$" : l; }
}  // namespace

double thz_per_inverse_time(const std::string& units) {
  if (units == "metal") return 1.0;  // 1/ps
  if (units == "real") return 1e3;   // 1/fs
  if (units == "si") return 1e-12;   // 1/s
  return 0;
}

Comparison compare(const std::vector<Curve>& curves, const std::string& reference, double k_max) {
  Comparison cmp;
  cmp.reference = reference;
  cmp.k_max = k_max;
  const auto it = std::find_if(curves.begin(), curves.end(), [&](const Curve& c) { return c.name == reference; });
  if (it == curves.end()) throw UsageError("compare.reference: no source named '" + reference + "'");
  const Curve& ref = *it;
  double wmax = 0;
  for (double w : ref.omega) wmax = std::max(wmax, std::abs(w));
  for (const auto& c : curves) {
    if (&c == &ref) continue;
    if (c.units != ref.units)
      throw UsageError("compare: source '" + c.name + "' is in " + c.units + " units, the reference in " + ref.units);
    const std::size_t nb = std::min(c.nbranch, ref.nbranch);
    std::vector<ComparisonRow> rows(nb);
    std::vector<double> sum2(nb, 0.0);
    // A source with no point within k_max (a trajectory's commensurate wave vectors may all lie
    // beyond it) is compared at its longest waves: the points of its smallest nonzero |q|.
    double qmin = std::numeric_limits<double>::infinity();
    for (const auto& pt : c.points)
      if (pt.q.norm() > 0) qmin = std::min(qmin, pt.q.norm());
    const double limit = k_max > 0 && qmin > k_max * (1 + 1e-12) && std::isfinite(qmin) ? qmin : k_max;
    for (auto& row : rows) row.k_limit = limit;
    for (std::size_t p = 0; p < c.points.size(); ++p) {
      if (limit > 0 && c.points[p].q.norm() > limit * (1 + 1e-9)) continue;
      const auto wr = reference_at(ref, c.points[p]);
      if (wr.empty()) continue;
      const auto ws = sorted_at(c, p);
      for (std::size_t b = 0; b < nb; ++b) {
        if (!(std::abs(wr[b]) > 1e-6 * wmax) || std::isnan(ws[b])) continue;
        const double e = std::abs(ws[b] - wr[b]) / std::abs(wr[b]);
        auto& row = rows[b];
        ++row.npoints;
        sum2[b] += e * e;
        if (e >= row.max_rel) row.max_rel = e, row.k_at_max = c.points[p].k;
      }
    }
    for (std::size_t b = 0; b < nb; ++b) {
      rows[b].source = c.name;
      rows[b].band = b;
      rows[b].rms_rel = rows[b].npoints ? std::sqrt(sum2[b] / static_cast<double>(rows[b].npoints)) : 0.0;
      cmp.rows.push_back(rows[b]);
    }
  }
  return cmp;
}

std::string Comparison::table() const {
  std::ostringstream o;
  o << "relative frequency errors against '" << reference << "'"
    << (k_max > 0 ? " for |q| <= " + g(k_max, 6) : std::string(" on the whole path")) << " (band i = i-th lowest):\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-20s %5s %8s %12s %12s %12s %12s\n", "source", "band", "points", "max_rel",
                "rms_rel", "k_at_max", "up_to_|q|");
  o << line;
  for (const auto& r : rows) {
    std::snprintf(line, sizeof line, "%-20s %5zu %8zu %12.4e %12.4e %12.5g %12.5g%s\n", r.source.c_str(), r.band,
                  r.npoints, r.max_rel, r.rms_rel, r.k_at_max, r.k_limit,
                  r.k_limit != k_max ? " (its longest waves)" : "");
    o << line;
  }
  return o.str();
}

void write_csv(const std::filesystem::path& file, const std::vector<Curve>& curves, const BrillouinPath& path) {
  std::ofstream out(file);
  if (!out) throw Error(file.string() + ": cannot write");
  const std::string units = curves.empty() ? "lj" : curves.front().units;
  const double thz = thz_per_inverse_time(units);
  out << "source,path,k,branch,omega" << (thz > 0 ? ",frequency_THz" : "")
      << ",label,kr1,kr2,kr3,qx,qy,qz,omega_error,linewidth\n";
  for (const auto& c : curves)
    for (std::size_t p = 0; p < c.points.size(); ++p) {
      const auto& kp = c.points[p];
      const Eigen::Vector3d kr = path.reduced(kp.q);
      const std::string seg = path.segments()[static_cast<std::size_t>(kp.segment)].name();
      for (std::size_t b = 0; b < c.nbranch; ++b) {
        const double w = c.w(p, b);
        out << c.name << "," << seg << "," << g(kp.k) << "," << b << "," << g(w);
        if (thz > 0) out << "," << g(w / kTwoPi * thz);
        out << "," << kp.label << "," << g(kr[0]) << "," << g(kr[1]) << "," << g(kr[2]) << "," << g(kp.q[0]) << ","
            << g(kp.q[1]) << "," << g(kp.q[2]) << ",";
        if (!c.omega_error.empty()) out << g(c.omega_error[p * c.nbranch + b]);
        out << ",";
        if (!c.linewidth.empty()) out << g(c.linewidth[p * c.nbranch + b]);
        out << "\n";
      }
    }
  out.flush();
  if (!out) throw Error(file.string() + ": write failed");
}

void write_h5(const std::filesystem::path& file, const std::vector<Curve>& curves, const BrillouinPath& path,
              const Comparison* cmp, const io::Provenance& prov) {
  const std::string units = curves.empty() ? "lj" : curves.front().units;
  const UnitSystem& us = cg::units(units);
  const auto f = h5::File::create(file);
  const auto& root = f.root();
  root.set_attr("schema_version", std::int64_t{1});
  root.set_attr("format", std::string("cg-dispersion"));
  root.set_attr("units", units);
  const auto pg = root.create("path");
  pg.set_attr("lattice", path.lattice());
  pg.set_attr("a", path.a());
  pg.set_attr("path", path.text());
  std::vector<std::string> tl;
  std::vector<double> tk;
  for (const auto& [l, k] : path.ticks()) tl.push_back(l), tk.push_back(k);
  pg.write_strings("tick_label", tl);
  pg.write("tick_k", tk, {static_cast<hsize_t>(tk.size())}, us.unit(Dim::inverse_length));
  std::vector<double> cell(9);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) cell[static_cast<std::size_t>(3 * r + c)] = path.cell()(c, r);  // rows = cell vectors
  pg.write("cell", cell, {3, 3}, us.unit(Dim::length));
  const double thz = thz_per_inverse_time(units);
  for (const auto& c : curves) {
    const auto sg = root.create("sources/" + c.name);
    sg.set_attr("kind", c.kind);
    sg.set_attr("method", c.method);
    sg.set_attr("units", c.units);
    sg.set_attr("nbranch", static_cast<std::int64_t>(c.nbranch));
    sg.write_strings("notes", c.notes.empty() ? std::vector<std::string>{""} : c.notes);
    const auto P = static_cast<hsize_t>(c.points.size()), nb = static_cast<hsize_t>(c.nbranch);
    std::vector<double> k, q, kr;
    std::vector<std::int32_t> seg;
    std::vector<std::string> lab;
    for (const auto& p : c.points) {
      k.push_back(p.k);
      const Eigen::Vector3d r = path.reduced(p.q);
      for (int j = 0; j < 3; ++j) q.push_back(p.q[j]), kr.push_back(r[j]);
      seg.push_back(p.segment);
      lab.push_back(p.label);
    }
    sg.write("k", k, {P}, us.unit(Dim::inverse_length));
    sg.write("q", q, {P, 3}, us.unit(Dim::inverse_length));
    sg.write("reduced", kr, {P, 3});
    sg.write("segment", seg, {P});
    sg.write_strings("label", lab.empty() ? std::vector<std::string>{} : lab);
    sg.write("omega", c.omega, {P, nb}, us.unit(Dim::angular_frequency));
    if (thz > 0) {
      std::vector<double> nu(c.omega.size());
      for (std::size_t i = 0; i < nu.size(); ++i) nu[i] = c.omega[i] / kTwoPi * thz;
      sg.write("frequency_THz", nu, {P, nb}, "THz");
    }
    if (!c.omega_error.empty()) sg.write("omega_error", c.omega_error, {P, nb}, us.unit(Dim::angular_frequency));
    if (!c.linewidth.empty()) sg.write("linewidth", c.linewidth, {P, nb}, us.unit(Dim::angular_frequency));
  }
  if (cmp) {
    const auto cg = root.create("comparison");
    cg.set_attr("reference", cmp->reference);
    cg.set_attr("k_max", cmp->k_max);
    std::vector<std::string> src;
    std::vector<std::int64_t> band, n;
    std::vector<double> mx, rms, kat, lim;
    for (const auto& r : cmp->rows) {
      src.push_back(r.source), band.push_back(static_cast<std::int64_t>(r.band)),
          n.push_back(static_cast<std::int64_t>(r.npoints));
      mx.push_back(r.max_rel), rms.push_back(r.rms_rel), kat.push_back(r.k_at_max), lim.push_back(r.k_limit);
    }
    cg.write_strings("source", src);
    cg.write("band", band);
    cg.write("npoints", n);
    cg.write("max_rel_error", mx);
    cg.write("rms_rel_error", rms);
    cg.write("k_at_max", kat, {static_cast<hsize_t>(kat.size())}, us.unit(Dim::inverse_length));
    cg.write("k_limit", lim, {static_cast<hsize_t>(lim.size())}, us.unit(Dim::inverse_length));
    cg.write_string("table", cmp->table());
  }
  io::write_provenance(root, prov);
}

void write_band_yaml(const std::filesystem::path& file, const Curve& c, const BrillouinPath& path) {
  std::ofstream out(file);
  if (!out) throw Error(file.string() + ": cannot write");
  const double thz = thz_per_inverse_time(c.units);
  const double fscale = (thz > 0 ? thz : 1.0) / kTwoPi;
  // Segments with points, in order.
  std::vector<int> segs;
  std::vector<int> nq;
  for (const auto& p : c.points) {
    if (segs.empty() || segs.back() != p.segment) segs.push_back(p.segment), nq.push_back(0);
    ++nq.back();
  }
  out << "# cg-dispersion: source '" << c.name << "' (" << c.kind << ", " << c.method << "), units " << c.units << "\n";
  out << "# frequency = omega / 2 pi in " << (thz > 0 ? "THz" : "1/time (" + c.units + " units)")
      << "; distance = k / 2 pi\n";
  out << "nqpoint: " << c.points.size() << "\nnpath: " << segs.size() << "\nsegment_nqpoint:\n";
  for (int n : nq) out << "- " << n << "\n";
  out << "labels:\n";
  for (int s : segs) {
    const auto& g0 = path.segments()[static_cast<std::size_t>(s)];
    out << "- [ '" << yaml_label(g0.from) << "', '" << yaml_label(g0.to) << "' ]\n";
  }
  const Eigen::Matrix3d A = path.cell(), Binv = A.inverse();  // rows of A^-1 = reciprocal vectors / 2 pi
  out << "reciprocal_lattice:\n";
  for (int j = 0; j < 3; ++j)
    out << "- [ " << g(Binv(j, 0)) << ", " << g(Binv(j, 1)) << ", " << g(Binv(j, 2)) << " ] # a*" << j + 1 << "\n";
  out << "natom: " << c.crystal.nbasis() << "\nlattice:\n";
  for (int j = 0; j < 3; ++j) out << "- [ " << g(A(0, j)) << ", " << g(A(1, j)) << ", " << g(A(2, j)) << " ]\n";
  out << "points:\n";
  const Eigen::Matrix3d Pinv = c.crystal.cell.inverse();
  for (std::size_t b = 0; b < c.crystal.nbasis(); ++b) {
    const Eigen::Vector3d s = Pinv * c.crystal.tau[b];
    out << "- symbol: X" << (c.crystal.species.empty() ? 0 : c.crystal.species[b]) << "\n  coordinates: [ " << g(s[0])
        << ", " << g(s[1]) << ", " << g(s[2]) << " ]\n  mass: " << g(c.crystal.mass[b]) << "\n";
  }
  out << "\nphonon:\n";
  for (std::size_t p = 0; p < c.points.size(); ++p) {
    const auto& kp = c.points[p];
    const Eigen::Vector3d r = path.reduced(kp.q);
    out << "- q-position: [ " << g(r[0], 10) << ", " << g(r[1], 10) << ", " << g(r[2], 10) << " ]\n";
    out << "  distance: " << g(kp.k / kTwoPi, 12) << "\n";
    if (!kp.label.empty()) out << "  label: '" << yaml_label(kp.label) << "'\n";
    out << "  band:\n";
    for (std::size_t b = 0; b < c.nbranch; ++b)
      out << "  - # " << b + 1 << "\n    frequency: " << g(c.w(p, b) * fscale, 12) << "\n";
    out << "\n";
  }
  out.flush();
  if (!out) throw Error(file.string() + ": write failed");
}

}  // namespace cg::dispersion
