// sqrt without errno so that the bond loops vectorize (std::sqrt of a negative never occurs here).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#include <algorithm>
#include <array>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <sstream>
#include <unordered_map>

#include <Eigen/Dense>

#include <omp.h>

#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/pd/model.hpp"
#include "kernels.hpp"
#include "node_sums.hpp"
#include "state_term.hpp"

namespace cg::pd {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kNearZero = 2.2204e-16;

// k_i = sum over the bonds of i of c_dir / r0 V_j beta (c_dir(k, d): d = 0 for i->j, 1 for j->i).
// C is a callable c(k, d), inlined (a std::function call per bond end was ~1/4 of the cost, perf).
// In parallel with the serial loop's bits (node_sums.hpp): the default time step does not depend
// on the thread count.
template <class C>
void stiffness_bond_based(const Bonds& bonds, const ForceInput& in, double delta, const C& c, std::vector<double>& k) {
  k.assign(in.n, 0.0);
  for_node_sums(bonds, [&](std::size_t i, std::size_t j, std::size_t q, bool own_i, bool own_j) {
    const double r0 = bonds.length(q);
    const double beta = partial_volume_scale(r0, delta, in.half_lc);
    if (own_i) k[i] += c(q, 0) / r0 * in.vol[j] * beta;
    if (own_j) k[j] += c(q, 1) / r0 * in.vol[i] * beta;
  });
}

// Pairwise forces of a central bond law (what pair_row of bond_kernels.inc evaluates, serially):
// the force on i per unit V_i V_j is c (y_j - y_i)/r with c the mean of the law's two ends
// (equal for every law but a table with two families on one bond, where the mean is the
// antisymmetric part of the pair: the momentum-conserving force).
template <class Law>
void law_pair_forces(const Law& law, const Bonds& b, const ForceInput& in, double delta, const Periodicity& ref,
                     PairForces& out) {
  const double half_lc = in.half_lc;
  const auto [pa, pb] = peri::partial_volume_coefficients(delta, half_lc);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      double d[3], z[3];
      for (std::size_t c = 0; c < 3; ++c) {
        d[c] = in.x[3 * i + c] - in.x[3 * j + c];
        z[c] = in.x0[3 * j + c] - in.x0[3 * i + c];
      }
      if (in.per.any) in.per.apply(d[0], d[1], d[2]);
      if (ref.any) ref.apply(z[0], z[1], z[2]);
      const double r = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      const double r0 = b.length(q);
      double dr = r - r0;
      dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
      const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
      const kernels::BondState st{q, i, j, dr / r0, dr, r0, 1.0 / r0, beta};
      const kernels::BondPair c = law.force(st);
      const double cm = 0.5 * (c.i + c.j) / r;
      const double g[3] = {-cm * d[0], -cm * d[1], -cm * d[2]};
      out.add(i, j, g, z);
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
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    kernels::best().pmb(c_, delta_, fail_, b, in, out, sc_);
  }
  void pair_forces(const Bonds& b, const ForceInput& in, const Periodicity& ref, PairForces& out) const override {
    law_pair_forces(kernels::PmbBond{c_}, b, in, delta_, ref, out);
  }
  bool bond_loop_contact() const override { return true; }
  std::optional<LammpsPeri> lammps_peri() const override {
    return LammpsPeri{"peri/pmb", {c_, delta_, fail_.s00, fail_.alpha}};
  }

 private:
  kernels::Scratch sc_;
};

// The central projection of a body's bonds: c = xi.C xi/|xi| per directed entry, no partial
// volumes (the body's volumes are in C).
class PmbPerBond final : public BondBasedModel {
 public:
  PmbPerBond(double delta, Failure f, const Body& body) : BondBasedModel("pmb_bond", delta, f, 0) {
    if (!body.has_bonds())
      throw UsageError("model pmb_bond: the body has no bonds (a body.h5 from cg-body, cg-homogenize or cg-rescale)");
    for (std::size_t k = 0; k < body.nbonds(); ++k) c_ = std::max(c_, central(body, k));
  }
  void setup(const Bonds& b, const ForceInput&, const Body& body) override {
    if (b.origin.size() != 2 * b.size()) throw Error("model pmb_bond: the bonds were not taken from the body");
    // Both ends take the mean of the two entries (a missing entry counts 0): the gradient of
    // U = 1/2 sum_I V_I sum_J V_J w_IJ with w = 1/2 c s^2 |xi|.
    cdir_.resize(2 * b.size());
    for (std::size_t q = 0; q < b.size(); ++q) {
      double c = 0;
      for (int d = 0; d < 2; ++d) {
        const std::int64_t e = b.origin[2 * q + static_cast<std::size_t>(d)];
        if (e >= 0) c += 0.5 * central(body, static_cast<std::size_t>(e));
      }
      cdir_[2 * q] = cdir_[2 * q + 1] = c;
    }
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    // An infinite horizon turns LAMMPS' partial-volume factor off (beta = 1 for every bond).
    kernels::best().pmb_per_bond(cdir_.data(), std::numeric_limits<double>::infinity(), fail_, b, in, out, sc_);
  }
  void pair_forces(const Bonds& b, const ForceInput& in, const Periodicity& ref, PairForces& out) const override {
    law_pair_forces(kernels::PerBondPmb{cdir_.data()}, b, in, std::numeric_limits<double>::infinity(), ref, out);
  }
  bool bond_loop_contact() const override { return true; }
  std::size_t bytes() const override { return cdir_.size() * sizeof(double); }
  void node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const override {
    ForceInput full = in;
    full.half_lc = 0;
    stiffness_bond_based(
        b, full, std::numeric_limits<double>::infinity(),
        [&](std::size_t q, int d) { return cdir_[2 * q + static_cast<std::size_t>(d)]; }, k);
  }
  static double central(const Body& body, std::size_t k) {
    const Eigen::Vector3d z(body.zeta[3 * k], body.zeta[3 * k + 1], body.zeta[3 * k + 2]);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&body.C[9 * k]);
    return z.dot(C * z) / z.norm();
  }

 private:
  std::vector<double> cdir_;  // 2 per bond: c of i -> j (acts on i), of j -> i (acts on j)
  kernels::Scratch sc_;
};

class TableModel final : public BondBasedModel {
 public:
  TableModel(std::vector<std::vector<double>> s, std::vector<std::vector<double>> f, double delta, Failure fail)
      : BondBasedModel("table", delta, fail, 0), s_(std::move(s)), f_(std::move(f)) {
    if (s_.empty() || s_.size() != f_.size()) throw Error("model table: needs at least one (stretch, force) table");
    for (std::size_t q = 0; q < s_.size(); ++q) {
      if (s_[q].size() < 2 || s_[q].size() != f_[q].size())
        throw Error("model table: family " + std::to_string(q) + ": needs >= 2 samples of stretch and force");
      for (std::size_t k = 1; k < s_[q].size(); ++k)
        if (!(s_[q][k] > s_[q][k - 1]))
          throw Error("model table: family " + std::to_string(q) + ": stretch must increase");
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
      const std::size_t q0 =
          std::clamp<std::size_t>(
              static_cast<std::size_t>(std::upper_bound(s_[q].begin(), s_[q].end(), 0.0) - s_[q].begin()), 1,
              s_[q].size() - 1) -
          1;
      const double h0 = 0.0 - s_[q][q0];
      const double sl0 = (f_[q][q0 + 1] - f_[q][q0]) / (s_[q][q0 + 1] - s_[q][q0]);
      const double at0 = F(s_[q][q0]) + f_[q][q0] * h0 + 0.5 * sl0 * h0 * h0;
      for (std::size_t k = 0; k < s_[q].size(); ++k) w[k] = F(s_[q][k]) - at0;
      w_.push_back(w);
      // equivalent micromodulus: slope at s = 0
      c_ = std::max(c_, std::abs(sl0));
    }
  }
  // Body tables: entry_family holds the table of each of the body's directed bond entries.
  // (The body's volumes are in its tables: no partial volumes then.)
  void use_body_tables(std::vector<std::int32_t> entry_family) {
    entry_family_ = std::move(entry_family);
    kernel_delta_ = std::numeric_limits<double>::infinity();
  }
  void setup(const Bonds& b, const ForceInput&, const Body&) override {
    if (entry_family_.empty()) return;
    if (b.origin.size() != 2 * b.size()) throw Error("model table: the bonds were not taken from the body");
    family_.resize(2 * b.size());
    for (std::size_t q = 0; q < 2 * b.size(); ++q) {
      if (b.origin[q] < 0)
        throw Error("model table: the body's bond lists are not symmetric (a bond entry has no mirror)");
      family_[q] = entry_family_[static_cast<std::size_t>(b.origin[q])];
    }
    entry_family_.clear();
    entry_family_.shrink_to_fit();
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    kernels::TableData t{&s_, &f_, &w_, family_.empty() ? nullptr : family_.data()};
    kernels::best().table(t, kernel_delta_, fail_, b, in, out, sc_);
  }
  void pair_forces(const Bonds& b, const ForceInput& in, const Periodicity& ref, PairForces& out) const override {
    const kernels::TableData t{&s_, &f_, &w_, family_.empty() ? nullptr : family_.data()};
    law_pair_forces(kernels::TableBond(t), b, in, kernel_delta_, ref, out);
  }
  bool bond_loop_contact() const override { return true; }
  std::size_t bytes() const override { return family_.size() * sizeof(std::int32_t); }

 private:
  std::vector<std::vector<double>> s_, f_, w_;
  std::vector<std::int32_t> entry_family_, family_;  // per body entry / 2 per stored bond
  double kernel_delta_ = delta_;                     // horizon of the partial-volume rule
  kernels::Scratch sc_;
};

// The body's own linearized bonds (cg/pd/model.hpp): bonds with equal (xi, f0, C) share a class
// (interior bonds of a periodic grid body, or of a perfect crystal, take a few hundred classes).
class LinearTensor final : public Model {
 public:
  LinearTensor(Failure f, const Body& body) : fail_(f) {
    if (!body.has_bonds() || body.nbonds() == 0)
      throw UsageError(
          "model linear_tensor: the body has no bonds (a body.h5 from cg-body, cg-homogenize or cg-rescale)");
    for (std::size_t k = 0; k < body.nbonds(); ++k) {
      const Eigen::Vector3d z(body.zeta[3 * k], body.zeta[3 * k + 1], body.zeta[3 * k + 2]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&body.C[9 * k]);
      horizon_ = std::max(horizon_, z.norm());
      c_ = std::max(c_, z.dot(C * z) / z.norm());
    }
    if (body.state) state_ = std::make_unique<StateTerm>(body);
  }
  std::string name() const override { return "linear_tensor"; }
  bool image_aware() const override { return true; }
  double horizon() const override { return horizon_; }
  double contact_micromodulus() const override { return c_; }
  const Failure& failure() const override { return fail_; }
  std::string describe() const override {
    std::ostringstream s;
    s.precision(17);
    s << "model=linear_tensor horizon=" << horizon_ << " s00=" << fail_.s00 << " alpha=" << fail_.alpha;
    return s.str();
  }
  void setup(const Bonds& b, const ForceInput&, const Body& body) override;
  // Force passes add the nodes' constant sums of V_J f0 over intact bonds (recomputed after a
  // bond breaks) and run the bond loop on C eta alone; energy passes take f0 bond by bond.
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    const bool energy = out.energy != nullptr;
    if (!energy) {
      if (f0_node_.size() != 3 * in.n) reference_forces(b, in);
      for (std::size_t k = 0; k < 3 * in.n; ++k) out.f[k] += f0_node_[k];
    }
    const std::size_t broken = out.broken;
    const kernels::TensorData td{cls_.data(), table_.data(), static_cast<std::int64_t>(classes()), horizon_, !energy};
    kernels::best().tensor(td, fail_, b, in, out, sc_);
    if (out.broken != broken) {
      f0_node_.clear();
      if (state_) state_->bonds_broke();
    }
    // Balanced families: the state forces vanish (cg/body/state.hpp); energy passes evaluate it.
    if (state_ && (energy || !state_->balanced())) state_->add(b, in, out);
  }
  bool bond_loop_contact() const override { return true; }
  void pair_forces(const Bonds& b, const ForceInput& in, const Periodicity& ref, PairForces& out) const override;
  std::size_t bytes() const override {
    return cls_.size() * sizeof(std::int32_t) + table_.size() * sizeof(double) + (state_ ? state_->bytes() : 0);
  }
  std::size_t classes() const { return table_.size() / kernels::kTensorStride; }
  // Bonds whose xi, f0 and C agree to this fraction of the largest magnitude of each share a class.
  static constexpr double kClassTolerance = 1e-12;
  // f0_node_ = sum over the intact bonds of each node of V_J f0 (f0 of the bond from that node).
  void reference_forces(const Bonds& b, const ForceInput& in);
  // k_i = sum_j V_j |C_ij|_2 (largest eigenvalue magnitude of the class's C).
  void node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const override;

 private:
  Failure fail_;
  double horizon_ = 0, c_ = 0;
  std::vector<std::int32_t> cls_;  // per stored bond
  std::vector<double> table_;      // kTensorStride columns of classes() values (laws/tensor.hpp)
  std::vector<double> f0_node_;    // 3N, empty when stale
  kernels::Scratch sc_;
  std::unique_ptr<StateTerm> state_;  // the body's many-body state term, if it has one
};

// The stored bonds' data (symmetrized entries), then classes of bonds whose data agree to
// kClassTolerance of each quantity's largest magnitude (xi, f0, C: the round-off by which
// equal bonds of a crystal or a grid body differ); a class takes its first bond's values.
void LinearTensor::setup(const Bonds& b, const ForceInput& in, const Body& body) {
  if (b.origin.size() != 2 * b.size()) throw Error("model linear_tensor: the bonds were not taken from the body");
  constexpr std::size_t S = kernels::kTensorStride;
  std::vector<double> data(S * b.size());
  for (std::size_t q = 0; q < b.size(); ++q) {
    // Entry i -> j (fw) and its mirror j -> i (rv); a missing one counts 0.
    const std::int64_t fw = b.origin[2 * q], rv = b.origin[2 * q + 1];
    double* t = &data[S * q];
    double C[3][3] = {};
    for (const std::int64_t e : {fw, rv}) {
      if (e < 0) continue;
      const double* Ce = &body.C[9 * static_cast<std::size_t>(e)];
      for (int r = 0; r < 3; ++r)
        for (int col = 0; col < 3; ++col) C[r][col] += 0.25 * (Ce[3 * r + col] + Ce[3 * col + r]);
    }
    for (std::size_t d = 0; d < 3; ++d) {
      t[d] =
          fw >= 0 ? body.zeta[3 * static_cast<std::size_t>(fw) + d] : -body.zeta[3 * static_cast<std::size_t>(rv) + d];
      t[3 + d] = 0.5 * ((fw >= 0 ? body.f0[3 * static_cast<std::size_t>(fw) + d] : 0.0) -
                        (rv >= 0 ? body.f0[3 * static_cast<std::size_t>(rv) + d] : 0.0));
    }
    t[6] = C[0][0];
    t[7] = C[1][1];
    t[8] = C[2][2];
    t[9] = C[0][1];
    t[10] = C[0][2];
    t[11] = C[1][2];
  }
  // Quanta: kClassTolerance of the largest |xi|, |f0| and |C| component.
  double scale[3] = {0, 0, 0};
  for (std::size_t k = 0; k < data.size(); ++k)
    scale[std::min<std::size_t>(k % S / 3, 2)] =
        std::max(scale[std::min<std::size_t>(k % S / 3, 2)], std::abs(data[k]));
  double quantum[S];
  for (std::size_t k = 0; k < S; ++k) {
    const double sc = scale[std::min<std::size_t>(k / 3, 2)];
    quantum[k] = sc > 0 ? kClassTolerance * sc : 1.0;
  }
  struct Hash {
    std::size_t operator()(const std::array<std::int64_t, S>& a) const {
      std::size_t h = 1469598103934665603ULL;
      for (const std::int64_t v : a) h = (h ^ static_cast<std::uint64_t>(v)) * 1099511628211ULL;
      return h;
    }
  };
  std::unordered_map<std::array<std::int64_t, S>, std::int32_t, Hash> index;
  cls_.resize(b.size());
  std::vector<double> rows;  // S per class
  for (std::size_t q = 0; q < b.size(); ++q) {
    std::array<std::int64_t, S> key{};
    for (std::size_t k = 0; k < S; ++k) key[k] = std::llround(data[S * q + k] / quantum[k]);
    const auto [it, fresh] = index.try_emplace(key, static_cast<std::int32_t>(index.size()));
    if (fresh)
      rows.insert(rows.end(), data.begin() + static_cast<std::ptrdiff_t>(S * q),
                  data.begin() + static_cast<std::ptrdiff_t>(S * (q + 1)));
    cls_[q] = it->second;
  }
  // Column-major for the kernels (laws/tensor.hpp).
  const std::size_t nc = index.size();
  table_.resize(rows.size());
  for (std::size_t c = 0; c < nc; ++c)
    for (std::size_t k = 0; k < S; ++k) table_[k * nc + c] = rows[S * c + k];
  if (state_) state_->setup(b, in, cls_.data(), table_.data(), nc);
}

void LinearTensor::reference_forces(const Bonds& b, const ForceInput& in) {
  const std::size_t nc = classes();
  f0_node_.assign(3 * in.n, 0.0);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const auto c = static_cast<std::size_t>(cls_[q]);
      for (std::size_t d = 0; d < 3; ++d) {
        const double f0 = table_[(3 + d) * nc + c];
        f0_node_[3 * i + d] += in.vol[j] * f0;
        f0_node_[3 * j + d] -= in.vol[i] * f0;
      }
    }
}

// Bond I -> J: g = f0 + C eta on I, eta = d - xi, d = y_J - y_I with the image nearest to xi
// (bond_kernels.inc, tensor_row).
void LinearTensor::pair_forces(const Bonds& b, const ForceInput& in, const Periodicity&, PairForces& out) const {
  const std::size_t nc = classes();
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      if (b.is_broken(q)) continue;
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const auto c = static_cast<std::size_t>(cls_[q]);
      auto t = [&](std::size_t col) { return table_[col * nc + c]; };
      double z[3], e[3];
      for (std::size_t k = 0; k < 3; ++k) {
        z[k] = t(k);
        e[k] = in.per.nearest_to(k, in.x[3 * j + k] - in.x[3 * i + k], z[k]) - z[k];
      }
      const double g[3] = {t(3) + t(6) * e[0] + t(9) * e[1] + t(10) * e[2],
                           t(4) + t(9) * e[0] + t(7) * e[1] + t(11) * e[2],
                           t(5) + t(10) * e[0] + t(11) * e[1] + t(8) * e[2]};
      out.add(i, j, g, z);
    }
  if (state_) state_->pair_forces(b, in, out);
}

void LinearTensor::node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const {
  const std::size_t nc = classes();
  std::vector<double> norm(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    auto t = [&](std::size_t col) { return table_[col * nc + c]; };
    Eigen::Matrix3d C;
    C << t(6), t(9), t(10), t(9), t(7), t(11), t(10), t(11), t(8);
    norm[c] = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvalues().cwiseAbs().maxCoeff();
  }
  k.assign(in.n, 0.0);
  for (std::size_t i = 0; i < in.n; ++i)
    for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
      const auto j = static_cast<std::size_t>(b.partner[q]);
      const double cq = norm[static_cast<std::size_t>(cls_[q])];
      k[i] += cq * in.vol[j];
      k[j] += cq * in.vol[i];
    }
  if (state_ && state_->ready()) state_->add_stiffness(b, in, k);
}

class LinearPmb final : public BondBasedModel {
 public:
  LinearPmb(double c, double delta) : BondBasedModel("linear", delta, Failure{}, c) {}
  // Per bond the periodic image n (integer per axis) that makes x0_i - x0_j + n L0 the nearest
  // reference vector (the box the bonds are built in: setup runs before any stretch_box), and
  // that vector. The bond's current vector is x_i - x_j + n L with the current box length L: its
  // relative displacement (u_i - u_j) + n (L - L0) is exactly u_i - u_j at a fixed box (the model
  // stays harmonic for any displacement) and the affine (F - 1) xi in a stretched one. n is the
  // engine's per-bond image (Bonds::image, n = -code's shift); the model keeps its own copy only
  // when the engine has none on a periodic body (use_bond_images(false), or a bond spanning more
  // than a box length).
  void setup(const Bonds& b, const ForceInput& in, const Body&) override {
    xi_.resize(3 * b.size());
    own_image_.clear();
    const bool own = in.per.any && b.image.empty();
    if (own) own_image_.assign(3 * b.size(), 0);
    for (std::size_t i = 0; i < in.n; ++i)
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
        const auto j = static_cast<std::size_t>(b.partner[k]);
        for (std::size_t c = 0; c < 3; ++c) {
          const double d = in.x0[3 * i + c] - in.x0[3 * j + c];
          const double n = in.per.p[c] ? -std::round(d / in.per.len[c]) : 0.0;
          if (own) own_image_[3 * k + c] = n;
          xi_[3 * k + c] = d + n * in.per.len[c];
        }
      }
  }
  std::size_t bytes() const override { return (xi_.size() + own_image_.size()) * sizeof(double); }
  // Serial loop over the bonds (each once, both ends): a reference model for small-displacement tests.
  // The relative displacement of a bond is its current minus its reference vector (setup).
  void compute(Bonds& bonds, const ForceInput& in, ForceOutput& out) override {
    const bool en = out.energy != nullptr;
    for (std::size_t i = 0; i < in.n; ++i) {
      for (auto k = static_cast<std::size_t>(bonds.offsets[i]); k < static_cast<std::size_t>(bonds.offsets[i + 1]);
           ++k) {
        if (bonds.is_broken(k)) continue;
        const auto j = static_cast<std::size_t>(bonds.partner[k]);
        const double dx = xi_[3 * k], dy = xi_[3 * k + 1], dz = xi_[3 * k + 2];
        double cur[3];
        current(bonds, in, i, j, k, cur);
        const double r0 = bonds.length(k);
        // current minus reference bond vector (see setup)
        const double du = (cur[0] - dx) * dx + (cur[1] - dy) * dy + (cur[2] - dz) * dz;  // xi_hat.(u_i-u_j) * r0
        const double beta = partial_volume_scale(r0, delta_, in.half_lc);
        const double s = du / (r0 * r0);  // linearized stretch
        const double g = -(c_ * s * beta) / r0;
        const double fi = g * in.vol[j], fj = g * in.vol[i];
        out.f[3 * i] += dx * fi;
        out.f[3 * i + 1] += dy * fi;
        out.f[3 * i + 2] += dz * fi;
        out.f[3 * j] -= dx * fj;
        out.f[3 * j + 1] -= dy * fj;
        out.f[3 * j + 2] -= dz * fj;
        const double vv = in.vol[i] * fi;  // = 0.5 (V_i fi + V_j fj), the two directed terms
        // virial sum F_i (x) y with y the current bond vector: the strain derivative of the energy
        const double yx = cur[0], yy = cur[1], yz = cur[2];
        out.virial[0] += vv * dx * yx;
        out.virial[1] += vv * dy * yy;
        out.virial[2] += vv * dz * yz;
        out.virial[3] += 0.5 * vv * (dx * yy + dy * yx);
        out.virial[4] += 0.5 * vv * (dx * yz + dz * yx);
        out.virial[5] += 0.5 * vv * (dy * yz + dz * yy);
        if (en) {
          const double w = 0.5 * 0.5 * c_ * s * s * r0 * beta;
          out.energy[i] += w * in.vol[j];
          out.energy[j] += w * in.vol[i];
        }
      }
    }
    for (std::size_t i = 0; i < in.n; ++i) out.s0_new[i] = DBL_MAX;
  }
  // The same bond terms: on i, (c s beta / r0) xi per unit V_i V_j, xi = x0_j - x0_i.
  void pair_forces(const Bonds& bonds, const ForceInput& in, const Periodicity&, PairForces& out) const override {
    for (std::size_t i = 0; i < in.n; ++i)
      for (auto k = static_cast<std::size_t>(bonds.offsets[i]); k < static_cast<std::size_t>(bonds.offsets[i + 1]);
           ++k) {
        if (bonds.is_broken(k)) continue;
        const auto j = static_cast<std::size_t>(bonds.partner[k]);
        double z[3], y[3], du = 0;
        current(bonds, in, i, j, k, y);
        for (std::size_t c = 0; c < 3; ++c) {
          z[c] = -xi_[3 * k + c];
          y[c] = -y[c];
        }
        for (std::size_t c = 0; c < 3; ++c) du += (y[c] - z[c]) * z[c];  // (u_j - u_i).xi, as compute()
        const double r0 = bonds.length(k);
        const double s = du / (r0 * r0);
        const double w = c_ * s * partial_volume_scale(r0, delta_, in.half_lc) / r0;
        const double g[3] = {w * z[0], w * z[1], w * z[2]};
        out.add(i, j, g, z);
      }
  }

 private:
  // x_i - x_j + n L, the current vector of bond k (i -> j reversed: from j to i). Bonds::image
  // holds (-n_c + 1) << 2c (bonds.hpp: its shift is x_i - x_j - m L, m = -n).
  void current(const Bonds& b, const ForceInput& in, std::size_t i, std::size_t j, std::size_t k, double* cur) const {
    for (std::size_t c = 0; c < 3; ++c) {
      double n = 0.0;
      if (in.per.p[c])
        n = own_image_.empty() ? -static_cast<double>(((b.image[k] >> (2 * c)) & 3) - 1) : own_image_[3 * k + c];
      cur[c] = in.x[3 * i + c] - in.x[3 * j + c] + (in.per.p[c] ? n * in.per.len[c] : 0.0);
    }
  }
  std::vector<double> xi_;         // 3 per bond: x0_i - x0_j + n L0
  std::vector<double> own_image_;  // 3 per bond: n, when Bonds::image is empty on a periodic body
};

class Lps final : public Model {
 public:
  Lps(double K, double G, double delta, Failure f, bool inverse)
      : K_(K), G_(G), delta_(delta), fail_(f), inverse_(inverse) {}
  std::string name() const override { return "lps"; }
  double horizon() const override { return delta_; }
  double contact_micromodulus() const override {
    return (18.0 * K_) / (3.141592653589793 * (delta_ * delta_) * (delta_ * delta_));
  }
  const Failure& failure() const override { return fail_; }
  std::string describe() const override {
    std::ostringstream s;
    s.precision(17);
    s << "model=lps K=" << K_ << " G=" << G_ << " horizon=" << delta_ << " s00=" << fail_.s00
      << " alpha=" << fail_.alpha << " influence=" << (inverse_ ? "inverse" : "one");
    return s.str();
  }
  double influence(double r0) const { return inverse_ ? 1.0 / r0 : 1.0; }
  // LAMMPS peri/lps has the influence function 1/|xi| only.
  std::optional<LammpsPeri> lammps_peri() const override {
    if (!inverse_) return std::nullopt;
    return LammpsPeri{"peri/lps", {K_, G_, delta_, fail_.s00, fail_.alpha}};
  }
  void setup(const Bonds& b, const ForceInput& in, const Body&) override { weighted_volumes(b, in); }
  void weighted_volumes(const Bonds& b, const ForceInput& in) {  // in parallel with the serial bits
    m_.assign(in.n, 0.0);
    theta_.assign(in.n, 0.0);
    for_node_sums(b, [&](std::size_t i, std::size_t j, std::size_t k, bool own_i, bool own_j) {
      const double r0 = b.length(k);
      const double w = influence(r0) * (r0 * r0) * partial_volume_scale(r0, delta_, in.half_lc);
      if (own_i) m_[i] += w * in.vol[j];
      if (own_j) m_[j] += w * in.vol[i];
    });
  }
  void node_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const override {
    // Equivalent bond stiffness of LPS: C ~ (18 K_eff / (pi delta^4)) / |xi| with K_eff = K + 4G/3.
    const double c = 18.0 * (K_ + 4.0 * G_ / 3.0) / (kPi * std::pow(delta_, 4));
    stiffness_bond_based(
        b, in, delta_, [&](std::size_t, int) { return c; }, k);
  }
  void compute(Bonds& b, const ForceInput& in, ForceOutput& out) override {
    if (m_.size() != in.n) weighted_volumes(b, in);
    kernels::LpsData L{K_, G_, inverse_, m_.data(), theta_.data()};
    kernels::best().lps(L, delta_, fail_, b, in, out, sc_);
  }
  bool bond_loop_contact() const override { return true; }
  const std::vector<double>& theta() const { return theta_; }
  // The dilatations at in.x (as lps_theta_row), then the bond law of the force pass.
  void pair_forces(const Bonds& b, const ForceInput& in, const Periodicity& ref, PairForces& out) const override {
    std::vector<double> th(in.n, 0.0), tm(in.n), im(in.n);
    for (std::size_t i = 0; i < in.n; ++i)
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
        if (b.is_broken(k)) continue;
        const auto j = static_cast<std::size_t>(b.partner[k]);
        double d[3];
        for (std::size_t c = 0; c < 3; ++c) d[c] = in.x[3 * i + c] - in.x[3 * j + c];
        if (in.per.any) in.per.apply(d[0], d[1], d[2]);
        const double r0 = b.length(k);
        double dr = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - r0;
        dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
        const double t = (inverse_ ? 1.0 : r0) * dr * partial_volume_scale(r0, delta_, in.half_lc);
        th[i] += t * in.vol[j];
        th[j] += t * in.vol[i];
      }
    for (std::size_t i = 0; i < in.n; ++i) {
      th[i] = m_[i] != 0.0 ? (3.0 / m_[i]) * th[i] : 0.0;
      im[i] = m_[i] != 0.0 ? 1.0 / m_[i] : 0.0;
      tm[i] = th[i] * im[i];
    }
    const double a1 = 3.0 * K_ - 5.0 * G_, g15 = 15.0 * G_;
    if (inverse_)
      law_pair_forces(kernels::LpsBond<true>{a1, g15, tm.data(), im.data(), th.data()}, b, in, delta_, ref, out);
    else
      law_pair_forces(kernels::LpsBond<false>{a1, g15, tm.data(), im.data(), th.data()}, b, in, delta_, ref, out);
  }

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

Failure read_bond_failure(const Config& cfg, const std::string& t) {
  Failure fl;
  fl.s00 = cfg.get_double(t + ".s00", std::numeric_limits<double>::infinity(), Range::positive());
  fl.alpha = cfg.get_double(t + ".alpha", 0.0, Range::nonnegative());
  return fl;
}

double read_horizon(const Config& cfg, const std::string& t, const Body& b) {
  const double delta = cfg.get_double(t + ".horizon", Range::positive());
  if (delta < b.spacing() * (1 - 1e-12))
    cfg.fail(t + ".horizon",
             "horizon " + std::to_string(delta) + " is below the lattice spacing " + std::to_string(b.spacing()));
  return delta;
}

}  // namespace

void Model::node_stiffness(const Bonds& bonds, const ForceInput& in, std::vector<double>& k) const {
  const double c = contact_micromodulus();
  stiffness_bond_based(
      bonds, in, horizon(), [&](std::size_t, int) { return c; }, k);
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
std::unique_ptr<Model> make_table(std::vector<std::vector<double>> s, std::vector<std::vector<double>> f, double delta,
                                  Failure fail) {
  return std::make_unique<TableModel>(std::move(s), std::move(f), delta, fail);
}
std::unique_ptr<Model> make_pmb_per_bond(double delta, Failure fail, const Body& body) {
  return std::make_unique<PmbPerBond>(delta, fail, body);
}
std::unique_ptr<Model> make_linear_tensor(Failure fail, const Body& body) {
  return std::make_unique<LinearTensor>(fail, body);
}

const Registry<ModelFactory>& model_registry() {
  static const Registry<ModelFactory> reg(
      "PD model",
      {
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
          {"table",
           "bond-based with tabulated force vs stretch (inline table or per-family tables of body.h5): horizon, "
           "stretch, "
           "force",
           [](const Config& c, const std::string& t, const Body& b) {
             const double delta = read_horizon(c, t, b);
             std::vector<std::vector<double>> s, f;
             if (c.has(t + ".stretch")) {
               s.push_back(c.get_doubles(t + ".stretch"));
               f.push_back(c.get_doubles(t + ".force"));
               if (s[0].size() != f[0].size()) c.fail(t + ".force", "needs as many values as stretch");
               return make_table(std::move(s), std::move(f), delta, read_bond_failure(c, t));
             }
             const body::BondTables tab = b.has_bonds() ? body::bond_force_tables(b) : body::BondTables{};
             if (tab.family.empty())
               c.fail(
                   t + ".stretch",
                   "missing (and the body has no force tables: only T = 0 pair bodies whose bonds carry their family "
                   "bond have them)");
             for (std::size_t k = 0; k < tab.tables; ++k) {
               const auto a = static_cast<std::ptrdiff_t>(k * tab.samples),
                          z = static_cast<std::ptrdiff_t>((k + 1) * tab.samples);
               s.emplace_back(tab.stretch.begin() + a, tab.stretch.begin() + z);
               f.emplace_back(tab.force.begin() + a, tab.force.begin() + z);
             }
             auto m = std::make_unique<TableModel>(std::move(s), std::move(f), delta, read_bond_failure(c, t));
             m->use_body_tables(tab.family);
             return std::unique_ptr<Model>(std::move(m));
           }},
          {"linear_tensor",
           "the body's linearized bonds (body.h5 micromodulus tensor C and reference force f0, "
           "f = f0 + C eta), the default for a body with bonds: s00, alpha",
           [](const Config& c, const std::string& t, const Body& b) {
             return make_linear_tensor(read_bond_failure(c, t), b);
           }},
          {"statistical",
           "the body's nonlinear family bonds (thermally averaged pair micropotentials Phi_b, W = sum P psi; "
           "pair bodies at any T): quadrature (Gauss-Hermite points per direction, 5 as cg-body)",
           [](const Config& c, const std::string& t, const Body& b) {
             return make_statistical(b, static_cast<int>(c.get_int(t + ".quadrature", 5, Range::between(1, 40))));
           }},
          {"pmb_bond",
           "central projection of the body's bonds (PMB with c = xi.C xi/|xi| per bond; drops the "
           "transverse stiffness and f0): horizon (default: longest bond), s00, alpha",
           [](const Config& c, const std::string& t, const Body& b) {
             double delta = 0;
             for (std::size_t k = 0; k < b.nbonds(); ++k)
               delta = std::max(delta, Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm());
             if (c.has(t + ".horizon")) delta = read_horizon(c, t, b);
             return make_pmb_per_bond(delta, read_bond_failure(c, t), b);
           }},
          {"lps",
           "linear peridynamic solid, ordinary state-based (LAMMPS peri/lps): K, G, horizon, s00, alpha, influence",
           [](const Config& c, const std::string& t, const Body& b) {
             const double delta = read_horizon(c, t, b);
             const double K = c.get_double(t + ".K", Range::positive());
             const double G = c.get_double(t + ".G", Range::positive());
             const std::string inf = c.get_choice(t + ".influence", {"inverse", "one"}, "inverse");
             return make_lps(K, G, delta, read_failure(c, t, K, delta), inf == "inverse");
           }},
      });
  return reg;
}

std::unique_ptr<Model> make_model(const Config& cfg, const std::string& t, const Body& body) {
  const std::vector<std::string> names = model_registry().names();
  // A body with its own bonds runs them as they are (linear_tensor) unless a model is named.
  const std::string name =
      body.has_bonds() ? cfg.get_choice(t + ".name", names, "linear_tensor") : cfg.get_choice(t + ".name", names);
  return model_registry().at(name).make(cfg, t, body);
}

}  // namespace cg::pd
