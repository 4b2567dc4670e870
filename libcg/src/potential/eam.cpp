// EAM (funcfl), EAM/alloy (setfl) and EAM/FS, reproducing LAMMPS' pair_eam tabulation:
// funcfl files are resampled with the same 4-point Lagrange formula (file2array), every table is
// turned into the same piecewise cubics (interpolate), and evaluated with the same index clamps,
// so energies and forces agree with LAMMPS to round-off.
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>

#include "cg/core/error.hpp"
#include "styles.hpp"

namespace cg::potential::detail {
namespace {

// Line-aware token reader: numbers may span lines; headers start on a fresh line.
class Reader {
 public:
  explicit Reader(const std::string& file) : file_(file) {
    std::ifstream in(file);
    if (!in) throw Error(file + ": cannot open EAM potential file");
    std::string l;
    while (std::getline(in, l)) lines_.push_back(l);
  }
  std::string line() {  // the next whole line (after any partly read one)
    if (tok_ > 0 || partial_) next_line_start();
    if (li_ >= lines_.size()) fail("unexpected end of file");
    return lines_[li_++];
  }
  std::vector<std::string> line_tokens() {
    std::istringstream s(line());
    std::vector<std::string> t;
    std::string w;
    while (s >> w) t.push_back(w);
    return t;
  }
  std::vector<double> doubles(std::size_t n) {
    std::vector<double> v;
    v.reserve(n);
    while (v.size() < n) {
      if (cur_.empty() || tok_ >= cur_.size()) {
        if (li_ >= lines_.size()) fail("file ends inside a table (wanted " + std::to_string(n) + " values)");
        std::istringstream s(lines_[li_++]);
        cur_.clear();
        std::string w;
        while (s >> w) cur_.push_back(w);
        tok_ = 0;
        partial_ = false;
        continue;
      }
      v.push_back(num(cur_[tok_++]));
      partial_ = tok_ < cur_.size();
    }
    return v;
  }
  double num(const std::string& s) const {
    char* end = nullptr;
    const double d = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0') fail("'" + s + "' is not a number");
    return d;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(file_ + ":" + std::to_string(li_) + ": " + what);
  }

 private:
  void next_line_start() {
    cur_.clear();
    tok_ = 0;
    partial_ = false;
  }
  std::string file_;
  std::vector<std::string> lines_;
  std::size_t li_ = 0;
  std::vector<std::string> cur_;
  std::size_t tok_ = 0;
  bool partial_ = false;
};

using Coeffs = std::vector<std::array<double, 7>>;  // 1-based like LAMMPS (index 0 unused)

// LAMMPS PairEAM::interpolate: f is 1-based, n values.
Coeffs interpolate(int n, double delta, const std::vector<double>& f) {
  if (n < 5 || f.size() < static_cast<std::size_t>(n + 1)) throw Error("EAM table with fewer than 5 points");
  Coeffs s(static_cast<std::size_t>(n) + 1);
  for (int m = 1; m <= n; m++) s[m][6] = f[m];
  s[1][5] = s[2][6] - s[1][6];
  s[2][5] = 0.5 * (s[3][6] - s[1][6]);
  s[n - 1][5] = 0.5 * (s[n][6] - s[n - 2][6]);
  s[n][5] = s[n][6] - s[n - 1][6];
  for (int m = 3; m <= n - 2; m++) s[m][5] = ((s[m - 2][6] - s[m + 2][6]) + 8.0 * (s[m + 1][6] - s[m - 1][6])) / 12.0;
  for (int m = 1; m <= n - 1; m++) {
    s[m][4] = 3.0 * (s[m + 1][6] - s[m][6]) - 2.0 * s[m][5] - s[m + 1][5];
    s[m][3] = s[m][5] + s[m + 1][5] - 2.0 * (s[m + 1][6] - s[m][6]);
  }
  s[n][4] = 0.0;
  s[n][3] = 0.0;
  for (int m = 1; m <= n; m++) {
    s[m][2] = s[m][5] / delta;
    s[m][1] = 2.0 * s[m][4] / delta;
    s[m][0] = 3.0 * s[m][3] / delta;
  }
  return s;
}

// LAMMPS file2array resampling of a funcfl table (1-based, nfile values, spacing dfile) at x.
double lagrange(const std::vector<double>& t, int nfile, double dfile, double x) {
  constexpr double sixth = 1.0 / 6.0;
  double p = x / dfile + 1.0;
  int k = static_cast<int>(p);
  k = std::min(k, nfile - 2);
  k = std::max(k, 2);
  p -= k;
  p = std::min(p, 2.0);
  const double c1 = -sixth * p * (p - 1.0) * (p - 2.0), c2 = 0.5 * (p * p - 1.0) * (p - 2.0),
               c3 = -0.5 * p * (p + 1.0) * (p - 2.0), c4 = sixth * p * (p * p - 1.0);
  return c1 * t[k - 1] + c2 * t[k] + c3 * t[k + 1] + c4 * t[k + 2];
}

std::vector<double> one_based(const std::vector<double>& v) {
  std::vector<double> o(v.size() + 1, 0.0);
  std::copy(v.begin(), v.end(), o.begin() + 1);
  return o;
}

class Eam final : public Potential {
 public:
  Eam(const std::string& kind, const std::string& file, const std::vector<std::string>& elements) : kind_(kind) {
    if (kind == "eam")
      read_funcfl(file);
    else
      read_setfl(file, elements, kind == "eam/fs");
    rdr_ = 1.0 / dr_;
    rdrho_ = 1.0 / drho_;
  }
  std::string style() const override { return kind_; }
  double cutoff() const override { return cut_; }
  bool embedded() const override { return true; }
  int ntypes() const override { return ntypes_; }

  Radial pair(int ti, int tj, double r) const override {
    if (r >= cut_) return {};
    const Radial z = spline_r(z2r_[type2z2r(ti, tj)], r);
    const double ir = 1.0 / r;
    const double phi = z.v * ir;
    const double dphi = z.d1 * ir - phi * ir;
    const double d2phi = z.d2 * ir - 2.0 * z.d1 * ir * ir + 2.0 * z.v * ir * ir * ir;
    return {phi, dphi, d2phi};
  }
  Radial density(int ti, int tj, double r) const override {
    if (r >= cut_) return {};
    return spline_r(rhor_[type2rhor(tj, ti)], r);
  }
  Radial embedding(int ti, double rho) const override {
    const Coeffs& s = frho_[type2frho(ti)];
    double p = rho * rdrho_ + 1.0;
    int m = static_cast<int>(p);
    m = std::max(1, std::min(m, nrho_ - 1));
    p -= m;
    const bool clipped = p > 1.0;
    p = std::min(p, 1.0);
    const auto& c = s[m];
    Radial out;
    out.d1 = (c[0] * p + c[1]) * p + c[2];
    out.v = ((c[3] * p + c[4]) * p + c[5]) * p + c[6];
    out.d2 = clipped ? 0.0 : (2.0 * c[0] * p + c[1]) * rdrho_;
    if (rho > rhomax_) out.v += out.d1 * (rho - rhomax_);
    return out;
  }

 private:
  Radial spline_r(const Coeffs& s, double r) const {
    double p = r * rdr_ + 1.0;
    int m = static_cast<int>(p);
    m = std::min(m, nr_ - 1);
    p -= m;
    const bool clipped = p > 1.0;
    p = std::min(p, 1.0);
    const auto& c = s[m];
    return {((c[3] * p + c[4]) * p + c[5]) * p + c[6], (c[0] * p + c[1]) * p + c[2],
            clipped ? 0.0 : (2.0 * c[0] * p + c[1]) * rdr_};
  }
  void check_type(int t) const {
    if (any_type_ && t >= 1) return;
    if (t < 1 || t > ntypes_)
      throw Error(kind_ + ": atom type " + std::to_string(t) + " has no element (potential covers " +
                  std::to_string(ntypes_) + " types)");
  }
  int type2frho(int t) const {
    check_type(t);
    return any_type_ ? 0 : map_[t - 1];
  }
  int type2rhor(int ti, int tj) const {  // LAMMPS type2rhor[ti][tj]
    check_type(ti);
    check_type(tj);
    if (any_type_) return 0;
    return fs_ ? map_[ti - 1] * nel_ + map_[tj - 1] : map_[ti - 1];
  }
  int type2z2r(int ti, int tj) const {
    check_type(ti);
    check_type(tj);
    if (any_type_) return 0;
    int irow = map_[ti - 1], icol = map_[tj - 1];
    if (irow < icol) std::swap(irow, icol);
    int n = 0;
    for (int m = 0; m < irow; m++) n += m + 1;
    return n + icol;
  }

  void read_funcfl(const std::string& file) {
    Reader rd(file);
    rd.line();                  // comment
    auto h = rd.line_tokens();  // ielem mass ...
    if (h.size() < 2) rd.fail("expected 'element-number mass' on line 2");
    auto g = rd.line_tokens();  // nrho drho nr dr cut
    if (g.size() < 5) rd.fail("expected 'nrho drho nr dr cutoff' on line 3");
    const int nrho_f = static_cast<int>(rd.num(g[0]));
    const double drho_f = rd.num(g[1]);
    const int nr_f = static_cast<int>(rd.num(g[2]));
    const double dr_f = rd.num(g[3]);
    cut_ = rd.num(g[4]);
    if (nrho_f < 5 || nr_f < 5) rd.fail("tables need at least 5 points");
    const auto frho_f = one_based(rd.doubles(nrho_f));
    const auto zr_f = one_based(rd.doubles(nr_f));
    const auto rhor_f = one_based(rd.doubles(nr_f));
    // file2array with one active file.
    dr_ = dr_f;
    drho_ = drho_f;
    const double rmax = (nr_f - 1) * dr_f;
    rhomax_ = (nrho_f - 1) * drho_f;
    nr_ = static_cast<int>(rmax / dr_ + 0.5);
    nrho_ = static_cast<int>(rhomax_ / drho_ + 0.5);
    std::vector<double> fr(nrho_ + 1, 0.0), rr(nr_ + 1, 0.0), zz(nr_ + 1, 0.0);
    for (int m = 1; m <= nrho_; m++) fr[m] = lagrange(frho_f, nrho_f, drho_f, (m - 1) * drho_);
    for (int m = 1; m <= nr_; m++) rr[m] = lagrange(rhor_f, nr_f, dr_f, (m - 1) * dr_);
    for (int m = 1; m <= nr_; m++) {
      const double zi = lagrange(zr_f, nr_f, dr_f, (m - 1) * dr_);
      zz[m] = 27.2 * 0.529 * zi * zi;
    }
    frho_.push_back(interpolate(nrho_, drho_, fr));
    rhor_.push_back(interpolate(nr_, dr_, rr));
    z2r_.push_back(interpolate(nr_, dr_, zz));
    nel_ = 1;
    any_type_ = true;  // every atom type uses the single file
  }

  void read_setfl(const std::string& file, const std::vector<std::string>& elements, bool fs) {
    fs_ = fs;
    Reader rd(file);
    rd.line();
    rd.line();
    rd.line();
    auto e = rd.line_tokens();
    if (e.empty()) rd.fail("expected 'nelements element...' on line 4");
    nel_ = static_cast<int>(rd.num(e[0]));
    if (nel_ < 1 || static_cast<int>(e.size()) < nel_ + 1) rd.fail("element list does not match its count");
    std::vector<std::string> names(e.begin() + 1, e.begin() + 1 + nel_);
    auto g = rd.line_tokens();
    if (g.size() < 5) rd.fail("expected 'nrho drho nr dr cutoff' on line 5");
    nrho_ = static_cast<int>(rd.num(g[0]));
    drho_ = rd.num(g[1]);
    nr_ = static_cast<int>(rd.num(g[2]));
    dr_ = rd.num(g[3]);
    cut_ = rd.num(g[4]);
    if (nrho_ < 5 || nr_ < 5) rd.fail("tables need at least 5 points");
    rhomax_ = (nrho_ - 1) * drho_;
    for (int i = 0; i < nel_; i++) {
      rd.line_tokens();  // ielem mass alat lattice
      frho_.push_back(interpolate(nrho_, drho_, one_based(rd.doubles(nrho_))));
      const int nden = fs ? nel_ : 1;
      for (int j = 0; j < nden; j++) rhor_.push_back(interpolate(nr_, dr_, one_based(rd.doubles(nr_))));
    }
    for (int i = 0; i < nel_; i++)
      for (int j = 0; j <= i; j++) z2r_.push_back(interpolate(nr_, dr_, one_based(rd.doubles(nr_))));
    if (elements.empty())
      throw UsageError(file + ": potential key 'elements' is required for " + kind_ + " (file has " + [&] {
        std::string s;
        for (auto& n : names) s += " " + n;
        return s;
      }() + ")");
    for (const auto& el : elements) {
      auto it = std::find(names.begin(), names.end(), el);
      if (it == names.end()) throw UsageError(file + ": element '" + el + "' is not in the file");
      map_.push_back(static_cast<int>(it - names.begin()));
    }
    ntypes_ = static_cast<int>(elements.size());
  }

  std::string kind_;
  bool fs_ = false, any_type_ = false;
  int nrho_ = 0, nr_ = 0, nel_ = 0, ntypes_ = 0;
  double drho_ = 0, dr_ = 0, rdr_ = 0, rdrho_ = 0, cut_ = 0, rhomax_ = 0;
  std::vector<Coeffs> frho_, rhor_, z2r_;
  std::vector<int> map_;
};

}  // namespace

std::unique_ptr<Potential> make_eam(const std::string& kind, const std::string& file,
                                    const std::vector<std::string>& elements) {
  return std::make_unique<Eam>(kind, file, elements);
}

}  // namespace cg::potential::detail
