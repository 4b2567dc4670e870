// lj/cut, morse, harmonic chain and LAMMPS pair tables.
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "cg/core/error.hpp"
#include "styles.hpp"

namespace cg::potential {

Radial Potential::density(int, int, double) const { return {}; }
Radial Potential::embedding(int, double) const { return {}; }

namespace detail {
namespace {

// E = 4 eps [(s/r)^12 - (s/r)^6] - shift, r < rc.
class LjCut final : public Potential {
 public:
  LjCut(double eps, double sig, double rc, bool shift) : eps_(eps), sig_(sig), rc_(rc) {
    if (shift) off_ = raw(rc).v;
  }
  std::string style() const override { return "lj/cut"; }
  double cutoff() const override { return rc_; }
  Radial pair(int, int, double r) const override {
    if (r >= rc_) return {};
    Radial q = raw(r);
    q.v -= off_;
    return q;
  }

 private:
  Radial raw(double r) const {
    const double sr = sig_ / r, sr2 = sr * sr, sr6 = sr2 * sr2 * sr2, sr12 = sr6 * sr6;
    return {4 * eps_ * (sr12 - sr6), 4 * eps_ * (-12 * sr12 + 6 * sr6) / r,
            4 * eps_ * (156 * sr12 - 42 * sr6) / (r * r)};
  }
  double eps_, sig_, rc_, off_ = 0;
};

// E = d0 [exp(-2 a (r - r0)) - 2 exp(-a (r - r0))] - shift, r < rc.
class Morse final : public Potential {
 public:
  Morse(double d0, double a, double r0, double rc, bool shift) : d0_(d0), a_(a), r0_(r0), rc_(rc) {
    if (shift) off_ = raw(rc).v;
  }
  std::string style() const override { return "morse"; }
  double cutoff() const override { return rc_; }
  Radial pair(int, int, double r) const override {
    if (r >= rc_) return {};
    Radial q = raw(r);
    q.v -= off_;
    return q;
  }

 private:
  Radial raw(double r) const {
    const double e = std::exp(-a_ * (r - r0_));
    return {d0_ * (e * e - 2 * e), d0_ * (-2 * a_ * e * e + 2 * a_ * e), d0_ * (4 * a_ * a_ * e * e - 2 * a_ * a_ * e)};
  }
  double d0_, a_, r0_, rc_, off_ = 0;
};

// E = mu/2 (r - r0)^2 between chain neighbours.
class Harmonic final : public Potential {
 public:
  Harmonic(double mu, double r0) : mu_(mu), r0_(r0) {}
  std::string style() const override { return "harmonic"; }
  double cutoff() const override { return std::numeric_limits<double>::infinity(); }
  Topology topology() const override { return Topology::chain; }
  Radial pair(int, int, double r) const override { return {0.5 * mu_ * (r - r0_) * (r - r0_), mu_ * (r - r0_), mu_}; }

 private:
  double mu_, r0_;
};

// Cubic spline through (x_i, y_i) with end slopes yp0, ypn (natural where |slope| > 0.99e30).
struct Spline {
  std::vector<double> x, y, y2;
  void build(std::vector<double> xs, std::vector<double> ys, double yp0, double ypn) {
    x = std::move(xs);
    y = std::move(ys);
    const std::size_t n = x.size();
    y2.assign(n, 0.0);
    std::vector<double> u(n, 0.0);
    if (yp0 > 0.99e30) {
      y2[0] = u[0] = 0;
    } else {
      y2[0] = -0.5;
      u[0] = (3 / (x[1] - x[0])) * ((y[1] - y[0]) / (x[1] - x[0]) - yp0);
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double sig = (x[i] - x[i - 1]) / (x[i + 1] - x[i - 1]);
      const double p = sig * y2[i - 1] + 2;
      y2[i] = (sig - 1) / p;
      u[i] = (y[i + 1] - y[i]) / (x[i + 1] - x[i]) - (y[i] - y[i - 1]) / (x[i] - x[i - 1]);
      u[i] = (6 * u[i] / (x[i + 1] - x[i - 1]) - sig * u[i - 1]) / p;
    }
    double qn = 0, un = 0;
    if (ypn <= 0.99e30) {
      qn = 0.5;
      un = (3 / (x[n - 1] - x[n - 2])) * (ypn - (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2]));
    }
    y2[n - 1] = (un - qn * u[n - 2]) / (qn * y2[n - 2] + 1);
    for (std::size_t k = n - 1; k-- > 0;) y2[k] = y2[k] * y2[k + 1] + u[k];
  }
  // value, derivative, second derivative
  Radial eval(double xv) const {
    std::size_t lo = 0, hi = x.size() - 1;
    while (hi - lo > 1) {
      const std::size_t k = (hi + lo) / 2;
      if (x[k] > xv)
        hi = k;
      else
        lo = k;
    }
    const double h = x[hi] - x[lo], a = (x[hi] - xv) / h, b = (xv - x[lo]) / h;
    Radial r;
    r.v = a * y[lo] + b * y[hi] + ((a * a * a - a) * y2[lo] + (b * b * b - b) * y2[hi]) * (h * h) / 6;
    r.d1 = (y[hi] - y[lo]) / h - (3 * a * a - 1) / 6 * h * y2[lo] + (3 * b * b - 1) / 6 * h * y2[hi];
    r.d2 = a * y2[lo] + b * y2[hi];
    return r;
  }
};

// LAMMPS pair table: energy from a spline of the e column, force from a spline of the f column
// (f = -dE/dr as the file gives it), as pair_style table spline does before its own resampling.
class Table final : public Potential {
 public:
  Table(const std::string& file, const std::string& keyword, double cut) {
    std::ifstream in(file);
    if (!in) throw Error(file + ": cannot open pair table file");
    std::string line;
    int lineno = 0;
    bool found = false;
    int n = 0;
    double fplo = 2e30, fphi = 2e30;
    while (std::getline(in, line)) {
      ++lineno;
      std::istringstream ls(line);
      std::string w;
      if (!(ls >> w) || w[0] == '#') continue;
      if (w != keyword) continue;
      found = true;
      if (!std::getline(in, line)) break;
      ++lineno;
      std::istringstream ps(line);
      std::string tok;
      while (ps >> tok) {
        if (tok == "N")
          ps >> n;
        else if (tok == "FPRIME")
          ps >> fplo >> fphi;
        else if (tok == "R" || tok == "RSQ") {
          double a, b;
          ps >> a >> b;
        } else if (tok == "BITMAP")
          throw Error(file + ":" + std::to_string(lineno) + ": BITMAP pair tables are not supported");
      }
      if (n < 2) throw Error(file + ":" + std::to_string(lineno) + ": table '" + keyword + "' needs N >= 2");
      std::vector<double> r, e, f;
      while (static_cast<int>(r.size()) < n && std::getline(in, line)) {
        ++lineno;
        std::istringstream ds(line);
        int idx;
        double rv, ev, fv;
        if (!(ds >> idx)) continue;
        if (!(ds >> rv >> ev >> fv)) throw Error(file + ":" + std::to_string(lineno) + ": expected 'index r e f'");
        r.push_back(rv);
        e.push_back(ev);
        f.push_back(fv);
      }
      if (static_cast<int>(r.size()) != n)
        throw Error(file + ": table '" + keyword + "' ends after " + std::to_string(r.size()) + " of " +
                    std::to_string(n) + " lines");
      for (int i = 1; i < n; ++i)
        if (!(r[i] > r[i - 1])) throw Error(file + ": table '" + keyword + "': r must increase");
      if (fplo > 1e30) {
        fplo = (f[1] - f[0]) / (r[1] - r[0]);
        fphi = (f[n - 1] - f[n - 2]) / (r[n - 1] - r[n - 2]);
      }
      rlo_ = r.front();
      rc_ = cut > 0 ? cut : r.back();
      if (rc_ > r.back() + 1e-12) throw Error(file + ": table '" + keyword + "': cutoff beyond the table");
      const double f0 = f.front(), fn = f.back();
      es_.build(r, e, -f0, -fn);
      fs_.build(r, f, fplo, fphi);
      break;
    }
    if (!found) throw Error(file + ": no table with keyword '" + keyword + "'");
  }
  std::string style() const override { return "table"; }
  double cutoff() const override { return rc_; }
  Radial pair(int, int, double r) const override {
    if (r >= rc_) return {};
    if (r < rlo_) throw Error("pair table: distance " + std::to_string(r) + " below the table's inner edge");
    const Radial e = es_.eval(r), f = fs_.eval(r);
    return {e.v, -f.v, -f.d1};
  }

 private:
  Spline es_, fs_;
  double rlo_ = 0, rc_ = 0;
};

}  // namespace

std::unique_ptr<Potential> make_lj_cut(double e, double s, double rc, bool shift) {
  return std::make_unique<LjCut>(e, s, rc, shift);
}
std::unique_ptr<Potential> make_morse(double d0, double a, double r0, double rc, bool shift) {
  return std::make_unique<Morse>(d0, a, r0, rc, shift);
}
std::unique_ptr<Potential> make_harmonic(double mu, double r0) { return std::make_unique<Harmonic>(mu, r0); }
std::unique_ptr<Potential> make_table(const std::string& file, const std::string& kw, double rc) {
  return std::make_unique<Table>(file, kw, rc);
}

}  // namespace detail
}  // namespace cg::potential
