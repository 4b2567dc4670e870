// sqrt without errno so that the bond loops vectorize (std::sqrt of a negative never occurs here).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <sstream>

#include <omp.h>

#include "cg/core/error.hpp"
#include "cg/pd/model.hpp"
#include "kernels.hpp"

namespace cg::pd {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kNearZero = 2.2204e-16;

// k_i = sum over the bonds of i of c_dir / r0 V_j beta (c_dir(k, d): d = 0 for i->j, 1 for j->i).
void stiffness_bond_based(const Bonds& bonds, const ForceInput& in, double delta, const std::function<double(std::size_t, int)>& c,
                          std::vector<double>& k) {
  k.assign(in.n, 0.0);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(bonds.offsets[i]); q < static_cast<std::size_t>(bonds.offsets[i + 1]); ++q) {
      const auto j = static_cast<std::size_t>(bonds.partner[q]);
      const double r0 = bonds.length(q);
      const double beta = partial_volume_scale(r0, delta, in.half_lc);
      k[i] += c(q, 0) / r0 * in.vol[j] * beta;
      k[j] += c(q, 1) / r0 * in.vol[i] * beta;
    }
}

class BondBasedModel : public Model {
 public:
  BondBasedModel(std::string name, double delta, Failure f, double c_equiv)
      : name_(std::move(name)), delta_(delta), fail_(f), c_(c_equiv) {}
  std::string name() const override { return name_; }
  double horizon() const override { return delta_; }
  double contact_micromodulus() const override { return c_; }
  const Failure& failure() const override { return fail_; }
  std::string describe() const override {
    std::ostringstream s;
    s.precision(17);
    s << "model=" << name_ << " c=" << c_ << " horizon=" << delta_ << " s00=" << fail_.s00 << " alpha=" << fail_.alpha;
    return s.str();
  }

 protected:
  std::string name_;
  double delta_;
  Failure fail_;
  double c_;
};

class Pmb final : public BondBasedModel {
 public:
  using BondBasedModel::BondBasedModel;
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override { kernels::best().pmb(c_, delta_, fail_, b, in, out, sc_); }
  bool bond_loop_contact() const override { return true; }

 private:
  kernels::Scratch sc_;
};

class PmbPerBond final : public BondBasedModel {
 public:
  using BondBasedModel::BondBasedModel;
  void setup(const Bonds& b, const ForceInput&) override {
    if (b.micromodulus.size() != 2 * b.size()) throw Error("model pmb_bond: the body has no per-bond micromodulus (/bonds/micromodulus)");
    double m = 0;
    for (double c : b.micromodulus) m = std::max(m, c);
    c_ = m;
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    kernels::best().pmb_per_bond(b.micromodulus.data(), delta_, fail_, b, in, out, sc_);
  }
  bool bond_loop_contact() const override { return true; }
  void node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const override {
    stiffness_bond_based(b, in, delta_, [&](std::size_t q, int d) { return b.micromodulus[2 * q + static_cast<std::size_t>(d)]; }, k);
  }

 private:
  kernels::Scratch sc_;
};

class TableModel final : public BondBasedModel {
 public:
  TableModel(std::vector<std::vector<double>> s, std::vector<std::vector<double>> f, double delta, Failure fail)
      : BondBasedModel("table", delta, fail, 0), s_(std::move(s)), f_(std::move(f)) {
    if (s_.empty() || s_.size() != f_.size()) throw Error("model table: needs at least one (stretch, force) table");
    for (std::size_t q = 0; q < s_.size(); ++q) {
      if (s_[q].size() < 2 || s_[q].size() != f_[q].size()) throw Error("model table: family " + std::to_string(q) + ": needs >= 2 samples of stretch and force");
      for (std::size_t k = 1; k < s_[q].size(); ++k)
        if (!(s_[q][k] > s_[q][k - 1])) throw Error("model table: family " + std::to_string(q) + ": stretch must increase");
      // cumulative integral from s = 0 (w(0) = 0): integrate the piecewise-linear f.
      std::vector<double> w(s_[q].size(), 0.0);
      auto F = [&](double x) {  // integral from s[0] to x
        double acc = 0;
        for (std::size_t k = 0; k + 1 < s_[q].size(); ++k) {
          const double a = s_[q][k], b = std::min(s_[q][k + 1], x);
          if (b <= a) break;
          const double fa = f_[q][k], slope = (f_[q][k + 1] - f_[q][k]) / (s_[q][k + 1] - s_[q][k]);
          acc += fa * (b - a) + 0.5 * slope * (b - a) * (b - a);
        }
        return acc;
      };
      // energy(x) = ww[q] + ... with ww at sample points measured from s = 0
      const std::size_t q0 = std::clamp<std::size_t>(
                                 static_cast<std::size_t>(std::upper_bound(s_[q].begin(), s_[q].end(), 0.0) - s_[q].begin()), 1,
                                 s_[q].size() - 1) - 1;
      const double h0 = 0.0 - s_[q][q0];
      const double sl0 = (f_[q][q0 + 1] - f_[q][q0]) / (s_[q][q0 + 1] - s_[q][q0]);
      const double at0 = F(s_[q][q0]) + f_[q][q0] * h0 + 0.5 * sl0 * h0 * h0;
      for (std::size_t k = 0; k < s_[q].size(); ++k) w[k] = F(s_[q][k]) - at0;
      w_.push_back(w);
      // equivalent micromodulus: slope at s = 0
      c_ = std::max(c_, std::abs(sl0));
    }
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    kernels::TableData t{&s_, &f_, &w_, b.family.empty() ? nullptr : b.family.data()};
    kernels::best().table(t, delta_, fail_, b, in, out, sc_);
  }
  bool bond_loop_contact() const override { return true; }

 private:
  std::vector<std::vector<double>> s_, f_, w_;
  kernels::Scratch sc_;
};

class LinearPmb final : public BondBasedModel {
 public:
  LinearPmb(double c, double delta) : BondBasedModel("linear", delta, Failure{}, c) {}
  // Serial loop over the bonds (each once, both ends): a reference model for small-displacement tests.
  void compute(Bonds& bonds, const ForceInput& in, ForceOutput& out) override {
    const bool en = out.energy != nullptr;
    const double* x = in.x;
    const double* x0 = in.x0;
    for (std::size_t i = 0; i < in.n; ++i) {
      const double ux = x[3 * i] - x0[3 * i], uy = x[3 * i + 1] - x0[3 * i + 1], uz = x[3 * i + 2] - x0[3 * i + 2];
      for (auto k = static_cast<std::size_t>(bonds.offsets[i]); k < static_cast<std::size_t>(bonds.offsets[i + 1]); ++k) {
        if (bonds.is_broken(k)) continue;
        const auto j = static_cast<std::size_t>(bonds.partner[k]);
        double dx = x0[3 * i] - x0[3 * j], dy = x0[3 * i + 1] - x0[3 * j + 1], dz = x0[3 * i + 2] - x0[3 * j + 2];
        if (in.per.any) in.per.apply(dx, dy, dz);
        const double r0 = bonds.length(k);
        const double du = (ux - (x[3 * j] - x0[3 * j])) * dx + (uy - (x[3 * j + 1] - x0[3 * j + 1])) * dy +
                          (uz - (x[3 * j + 2] - x0[3 * j + 2])) * dz;  // xi_hat.(u_i-u_j) * r0
        const double beta = partial_volume_scale(r0, delta_, in.half_lc);
        const double s = du / (r0 * r0);  // linearized stretch
        const double g = -(c_ * s * beta) / r0;
        const double fi = g * in.vol[j], fj = g * in.vol[i];
        out.f[3 * i] += dx * fi; out.f[3 * i + 1] += dy * fi; out.f[3 * i + 2] += dz * fi;
        out.f[3 * j] -= dx * fj; out.f[3 * j + 1] -= dy * fj; out.f[3 * j + 2] -= dz * fj;
        if (en) {
          const double w = 0.5 * 0.5 * c_ * s * s * r0 * beta;
          out.energy[i] += w * in.vol[j];
          out.energy[j] += w * in.vol[i];
          const double vv = in.vol[i] * fi;  // = 0.5 (V_i fi + V_j fj), the two directed terms
          out.virial[0] += vv * dx * dx; out.virial[1] += vv * dy * dy; out.virial[2] += vv * dz * dz;
          out.virial[3] += vv * dx * dy; out.virial[4] += vv * dx * dz; out.virial[5] += vv * dy * dz;
        }
      }
    }
    for (std::size_t i = 0; i < in.n; ++i) out.s0_new[i] = DBL_MAX;
  }
};

class Lps final : public Model {
 public:
  Lps(double K, double G, double delta, Failure f, bool inverse)
      : K_(K), G_(G), delta_(delta), fail_(f), inverse_(inverse) {}
  std::string name() const override { return "lps"; }
  double horizon() const override { return delta_; }
  double contact_micromodulus() const override { return (18.0 * K_) / (3.141592653589793 * (delta_ * delta_) * (delta_ * delta_)); }
  const Failure& failure() const override { return fail_; }
  std::string describe() const override {
    std::ostringstream s;
    s.precision(17);
    s << "model=lps K=" << K_ << " G=" << G_ << " horizon=" << delta_ << " s00=" << fail_.s00 << " alpha=" << fail_.alpha
      << " influence=" << (inverse_ ? "inverse" : "one");
    return s.str();
  }
  double influence(double r0) const { return inverse_ ? 1.0 / r0 : 1.0; }
  void setup(const Bonds& b, const ForceInput& in) override {
    m_.assign(in.n, 0.0);
    theta_.assign(in.n, 0.0);
    for (std::size_t i = 0; i < in.n; ++i)
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
        const auto j = static_cast<std::size_t>(b.partner[k]);
        const double r0 = b.length(k);
        const double w = influence(r0) * (r0 * r0) * partial_volume_scale(r0, delta_, in.half_lc);
        m_[i] += w * in.vol[j];
        m_[j] += w * in.vol[i];
      }
  }
  void node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const override {
    // Equivalent bond stiffness of LPS: C ~ (18 K_eff / (pi delta^4)) / |xi| with K_eff = K + 4G/3.
    const double c = 18.0 * (K_ + 4.0 * G_ / 3.0) / (kPi * std::pow(delta_, 4));
    stiffness_bond_based(b, in, delta_, [&](std::size_t, int) { return c; }, k);
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    if (m_.size() != in.n) setup(b, in);
    kernels::LpsData L{K_, G_, inverse_, m_.data(), theta_.data()};
    kernels::best().lps(L, delta_, fail_, b, in, out, sc_);
  }
  bool bond_loop_contact() const override { return true; }
  const std::vector<double>& theta() const { return theta_; }

 private:
  double K_, G_, delta_;
  Failure fail_;
  bool inverse_;
  std::vector<double> m_, theta_;
  kernels::Scratch sc_;
};

Failure read_failure(const Config& cfg, const std::string& t, double K, double delta) {
  Failure f;
  if (cfg.has(t + ".fracture_energy")) {
    if (cfg.has(t + ".s00")) cfg.fail(t + ".fracture_energy", "give either s00 or fracture_energy, not both");
    f.s00 = critical_stretch_from_fracture_energy(cfg.get_double(t + ".fracture_energy", Range::positive()), K, delta);
    f.alpha = 0;
  } else {
    f.s00 = cfg.get_double(t + ".s00", std::numeric_limits<double>::infinity(), Range::positive());
    f.alpha = cfg.get_double(t + ".alpha", 0.0, Range::nonnegative());
  }
  return f;
}

double read_horizon(const Config& cfg, const std::string& t, const Body& b) {
  const double delta = cfg.get_double(t + ".horizon", Range::positive());
  if (delta < b.lattice_spacing * (1 - 1e-12))
    cfg.fail(t + ".horizon", "horizon " + std::to_string(delta) + " is below the lattice spacing " + std::to_string(b.lattice_spacing));
  return delta;
}

}  // namespace

void Model::node_stiffness(const Bonds& bonds, const ForceInput& in, std::vector<double>& k) const {
  const double c = contact_micromodulus();
  stiffness_bond_based(bonds, in, horizon(), [&](std::size_t, int) { return c; }, k);
}

double critical_stretch_from_fracture_energy(double G0, double K, double delta) {
  return std::sqrt(5.0 * G0 / (9.0 * K * delta));
}

std::unique_ptr<Model> make_pmb(double c, double delta, Failure fail) {
  return std::make_unique<Pmb>("pmb", delta, fail, c);
}
std::unique_ptr<Model> make_linear_pmb(double c, double delta) { return std::make_unique<LinearPmb>(c, delta); }
std::unique_ptr<Model> make_lps(double K, double G, double delta, Failure fail, bool inverse) {
  return std::make_unique<Lps>(K, G, delta, fail, inverse);
}
std::unique_ptr<Model> make_table(std::vector<std::vector<double>> s, std::vector<std::vector<double>> f, double delta, Failure fail) {
  return std::make_unique<TableModel>(std::move(s), std::move(f), delta, fail);
}
std::unique_ptr<Model> make_pmb_per_bond(double delta, Failure fail) {
  return std::make_unique<PmbPerBond>("pmb_bond", delta, fail, 0.0);
}

const std::vector<ModelInfo>& model_registry() {
  static const std::vector<ModelInfo> reg = {
      {"pmb", "prototype microelastic brittle bond-based (LAMMPS peri/pmb): c, horizon, s00, alpha",
       [](const Config& c, const std::string& t, const Body& b) {
         const double delta = read_horizon(c, t, b);
         const double mm = c.get_double(t + ".c", Range::positive());
         return make_pmb(mm, delta, read_failure(c, t, mm * kPi * std::pow(delta, 4) / 18.0, delta));
       }},
      {"linear", "linearized PMB bond-based (small displacements): c, horizon",
       [](const Config& c, const std::string& t, const Body& b) {
         const double delta = read_horizon(c, t, b);
         return make_linear_pmb(c.get_double(t + ".c", Range::positive()), delta);
       }},
      {"table", "bond-based with tabulated force vs stretch (inline table or per-family tables of body.h5): horizon, stretch, force",
       [](const Config& c, const std::string& t, const Body& b) {
         const double delta = read_horizon(c, t, b);
         std::vector<std::vector<double>> s, f;
         if (c.has(t + ".stretch")) {
           s.push_back(c.get_doubles(t + ".stretch"));
           f.push_back(c.get_doubles(t + ".force"));
           if (s[0].size() != f[0].size()) c.fail(t + ".force", "needs as many values as stretch");
         } else {
           if (b.bonds.table_stretch.empty()) c.fail(t + ".stretch", "missing (and the body has no /bonds/tables)");
           s = b.bonds.table_stretch;
           f = b.bonds.table_force;
         }
         Failure fl;
         fl.s00 = c.get_double(t + ".s00", std::numeric_limits<double>::infinity(), Range::positive());
         fl.alpha = c.get_double(t + ".alpha", 0.0, Range::nonnegative());
         return make_table(std::move(s), std::move(f), delta, fl);
       }},
      {"pmb_bond", "PMB with a per-bond micromodulus from body.h5 (/bonds/micromodulus): horizon, s00, alpha",
       [](const Config& c, const std::string& t, const Body& b) {
         const double delta = read_horizon(c, t, b);
         Failure fl;
         fl.s00 = c.get_double(t + ".s00", std::numeric_limits<double>::infinity(), Range::positive());
         fl.alpha = c.get_double(t + ".alpha", 0.0, Range::nonnegative());
         return make_pmb_per_bond(delta, fl);
       }},
      {"lps", "linear peridynamic solid, ordinary state-based (LAMMPS peri/lps): K, G, horizon, s00, alpha, influence",
       [](const Config& c, const std::string& t, const Body& b) {
         const double delta = read_horizon(c, t, b);
         const double K = c.get_double(t + ".K", Range::positive());
         const double G = c.get_double(t + ".G", Range::positive());
         const std::string inf = c.get_choice(t + ".influence", {"inverse", "one"}, "inverse");
         return make_lps(K, G, delta, read_failure(c, t, K, delta), inf == "inverse");
       }},
  };
  return reg;
}

std::unique_ptr<Model> make_model(const Config& cfg, const std::string& t, const Body& body) {
  std::vector<std::string> names;
  for (const auto& m : model_registry()) names.push_back(m.name);
  const std::string name = cfg.get_choice(t + ".name", names);
  for (const auto& m : model_registry())
    if (m.name == name) return m.make(cfg, t, body);
  cfg.fail(t + ".name", "unknown model");
}

}  // namespace cg::pd
