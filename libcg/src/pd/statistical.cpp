// Model `statistical`: the nonlinear family bonds of a pair body (cg/pd/model.hpp).
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <map>
#include <sstream>

#include <omp.h>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/pd/model.hpp"

namespace cg::pd {
namespace {

// One family bond b of node I: W_I gets 1/2 c_b Phi_b(s_b Y), Y = sum_m N_m d_m, d_m the current
// vector from I to node J_m (image nearest to its reference vector zeta_m).
struct Term {
  std::size_t node = 0;
  std::size_t family = 0;
  std::size_t first = 0, count = 0;  // its stencil entries
};
struct Stencil {
  std::size_t node = 0;
  double weight = 0;
  Eigen::Vector3d zeta = Eigen::Vector3d::Zero();
};

// Current vector from node I to stencil node st.node, image nearest to st.zeta.
Eigen::Vector3d current(const ForceInput& in, std::size_t I, const Stencil& st) {
  Eigen::Vector3d d;
  for (std::size_t c = 0; c < 3; ++c) {
    d[static_cast<long>(c)] =
        in.per.nearest_to(c, in.x[3 * st.node + c] - in.x[3 * I + c], st.zeta[static_cast<long>(c)]);
  }
  return d;
}

class Statistical final : public Model {
 public:
  Statistical(const Body& body, int quadrature) : ev_(body.potential, quadrature), quadrature_(quadrature) {
    if (body.embedded)
      throw UsageError(
          "model statistical: an EAM body carries linearized bonds only (its embedding energy is not pairwise); "
          "use linear_tensor");
    if (body.family.empty() || body.potential.empty())
      throw UsageError(
          "model statistical: the body has no family bonds and potential (a body.h5 from cg-body, cg-homogenize or "
          "cg-rescale)");
    for (std::size_t k = 0; k < body.nbonds(); ++k) {
      const Eigen::Vector3d z(body.zeta[3 * k], body.zeta[3 * k + 1], body.zeta[3 * k + 2]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&body.C[9 * k]);
      horizon_ = std::max(horizon_, z.norm());
      c_ = std::max(c_, z.dot(C * z) / z.norm());
    }
  }
  std::string name() const override { return "statistical"; }
  double horizon() const override { return horizon_; }
  double contact_micromodulus() const override { return c_; }
  const Failure& failure() const override { return fail_; }
  bool image_aware() const override { return true; }
  std::string describe() const override {
    std::ostringstream s;
    s.precision(17);
    s << "model=statistical horizon=" << horizon_ << " quadrature=" << quadrature_;
    return s.str();
  }
  std::size_t bytes() const override {
    return terms_.size() * sizeof(Term) + stencil_.size() * sizeof(Stencil) +
           family_.size() * (sizeof(body::FamilyBond) + sizeof(body::BondEvaluator::Axes));
  }
  void setup(const Bonds& bonds, const ForceInput& in, const Body& body) override;
  void compute(Bonds& bonds, const ForceInput& in, ForceOutput& out) override;
  void node_stiffness(const Bonds&, const ForceInput&, std::vector<double>& k) const override { k = stiffness_; }
  void pair_forces(const Bonds& bonds, const ForceInput& in, const Periodicity& ref, PairForces& out) const override;

 private:
  void stencils_atomistic(const Body& body);
  void stencils_grid(const Body& body);

  body::BondEvaluator ev_;
  int quadrature_;
  Failure fail_;  // no failure: the family bonds do not break
  double horizon_ = 0, c_ = 0;
  std::vector<body::FamilyBond> family_;
  std::vector<body::BondEvaluator::Axes> axes_;  // per family bond
  std::vector<Term> terms_;
  std::vector<Stencil> stencil_;
  std::vector<double> stiffness_;
  std::vector<std::vector<double>> thread_f_, thread_e_;  // per thread: node forces [E/L], energy densities
  std::vector<double> thread_v_;                          // per thread: 6 virial components
};

// Atomistic bodies: family bond f of node I is carried in full by the body bond k with
// family_of_bond[k] = f (partner J, vector zeta_k).
void Statistical::stencils_atomistic(const Body& body) {
  std::vector<std::int64_t> bond_of(body.family.size(), -1);
  for (std::size_t k = 0; k < body.nbonds(); ++k)
    if (body.family_of_bond[k] >= 0)
      bond_of[static_cast<std::size_t>(body.family_of_bond[k])] = static_cast<std::int64_t>(k);
  for (std::size_t I = 0; I < body.nodes(); ++I)
    for (auto f = static_cast<std::size_t>(body.family_offsets[I]);
         f < static_cast<std::size_t>(body.family_offsets[I + 1]); ++f) {
      const std::int64_t k = bond_of[f];
      if (k < 0)
        throw Error(body.source + ": family bond " + std::to_string(f) + " of node " + std::to_string(body.node_id(I)) +
                    " is carried by no bond");
      const auto ku = static_cast<std::size_t>(k);
      const auto J = static_cast<std::size_t>(body.partner[ku]);
      terms_.push_back({I, f, stencil_.size(), 1});
      stencil_.push_back({J, 1.0, Eigen::Vector3d(body.zeta[3 * ku], body.zeta[3 * ku + 1], body.zeta[3 * ku + 2])});
    }
}

// Grid bodies: the deformation at x_I + xi_b is interpolated from the grid nodes with the
// weights of the bonds' re-discretization (body::split_on_grid), so that Y = F xi exactly for
// every homogeneous deformation F: the nonlinear energy of every homogeneous deformation is the
// family's (body::homogeneous_energy). Nodes are found by their grid index (the engine has
// reordered them).
void Statistical::stencils_grid(const Body& body) {
  const body::Grid g = body::grid_of(body);
  if (g.size() != body.nodes()) throw Error(body.source + ": grid_shape does not match the node count");
  std::vector<std::size_t> node_at(g.size(), body.nodes()), index(body.nodes());
  for (std::size_t I = 0; I < body.nodes(); ++I) {
    std::size_t lin = 0, stride = 1;
    for (std::size_t d = 0; d < 3; ++d) {
      const long c = std::lround((body.x[3 * I + d] - g.lo[d]) / g.h[d] - 0.5);
      if (c < 0 || c >= g.n[d])
        throw Error(body.source + ": node " + std::to_string(body.node_id(I)) + " is off its grid");
      lin += static_cast<std::size_t>(c) * stride;
      stride *= static_cast<std::size_t>(g.n[d]);
    }
    if (node_at[lin] != body.nodes()) throw Error(body.source + ": two nodes on one grid point");
    node_at[lin] = I;
    index[I] = lin;
  }
  for (std::size_t I = 0; I < body.nodes(); ++I)
    for (auto f = static_cast<std::size_t>(body.family_offsets[I]);
         f < static_cast<std::size_t>(body.family_offsets[I + 1]); ++f) {
      const auto split = body::split_on_grid(g, index[I], body.family[f].xi);
      terms_.push_back({I, f, stencil_.size(), split.size()});
      for (const auto& sp : split)
        stencil_.push_back(
            {node_at[sp.node], sp.weight, Eigen::Vector3d(sp.m[0] * g.h[0], sp.m[1] * g.h[1], sp.m[2] * g.h[2])});
    }
}

void Statistical::setup(const Bonds&, const ForceInput& in, const Body& body) {
  family_ = body.family;
  axes_.resize(family_.size());
  for (std::size_t f = 0; f < family_.size(); ++f) axes_[f] = body::BondEvaluator::axes(family_[f]);
  terms_.clear();
  stencil_.clear();
  const bool carried =
      std::all_of(body.family_of_bond.begin(), body.family_of_bond.end(), [](std::int64_t f) { return f >= 0; });
  if (carried && body.has_bonds())
    stencils_atomistic(body);
  else
    stencils_grid(body);
  // Stable step: the body's linear bonds, k_I = sum_J V_J |C_IJ|_2.
  stiffness_.assign(in.n, 0.0);
  for (std::size_t I = 0; I < body.nodes(); ++I)
    for (auto k = static_cast<std::size_t>(body.offsets[I]); k < static_cast<std::size_t>(body.offsets[I + 1]); ++k) {
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&body.C[9 * k]);
      const Eigen::Matrix3d Cs = 0.5 * (C + C.transpose());
      stiffness_[I] += body.volume[static_cast<std::size_t>(body.partner[k])] *
                       Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Cs).eigenvalues().cwiseAbs().maxCoeff();
    }
}

// U = sum_I V_I W_I, W_I = 1/2 sum_b c_b Phi_b(s_b Y_b): term (I, b) adds the force
// 1/2 V_I c_b g to node I and -1/2 V_I c_b N_m g to node J_m (g = grad Phi_b at Y_b), the
// energy density 1/2 c_b Phi_b to W_I, and -1/2 V_I c_b Y (x) g to the virial. Threads sum into
// private node arrays, reduced in thread order (deterministic for a fixed thread count).
void Statistical::compute(Bonds&, const ForceInput& in, ForceOutput& out) {
  const std::size_t n = in.n;
  const int T = n >= kOmpMinNodes ? omp_get_max_threads() : 1;
  thread_f_.resize(static_cast<std::size_t>(T));
  thread_e_.resize(static_cast<std::size_t>(T));
  const bool energy = out.energy != nullptr;
  const double L[3] = {in.per.len[0], in.per.len[1], in.per.len[2]};
  const double iL[3] = {in.per.p[0] ? 1 / L[0] : 0.0, in.per.p[1] ? 1 / L[1] : 0.0, in.per.p[2] ? 1 / L[2] : 0.0};
  thread_v_.assign(6 * static_cast<std::size_t>(T), 0.0);
#pragma omp parallel num_threads(T) if (T > 1)
  {
    const auto t = static_cast<std::size_t>(T > 1 ? omp_get_thread_num() : 0);
    std::vector<double>& F = thread_f_[t];
    std::vector<double>& E = thread_e_[t];
    F.assign(3 * n, 0.0);
    if (energy) E.assign(n, 0.0);
    double* v = &thread_v_[6 * t];
#pragma omp for schedule(static)
    for (std::size_t q = 0; q < terms_.size(); ++q) {
      const Term& tm = terms_[q];
      const std::size_t I = tm.node;
      Eigen::Vector3d Y = Eigen::Vector3d::Zero();
      for (std::size_t s = tm.first; s < tm.first + tm.count; ++s) {
        const Stencil& st = stencil_[s];
        Eigen::Vector3d d;
        for (int c = 0; c < 3; ++c) {
          double dc = in.x[3 * st.node + static_cast<std::size_t>(c)] - in.x[3 * I + static_cast<std::size_t>(c)];
          dc -= L[c] * std::nearbyint((dc - st.zeta[c]) * iL[c]);
          d[c] = dc;
        }
        Y += st.weight * d;
      }
      const body::FamilyBond& fb = family_[tm.family];
      Eigen::Vector3d g;
      const double phi = ev_.energy(fb, axes_[tm.family], Y, &g);
      const double w = 0.5 * in.vol[I] * fb.weight;  // V_I c_b / 2
      for (int c = 0; c < 3; ++c) F[3 * I + static_cast<std::size_t>(c)] += w * g[c];
      for (std::size_t s = tm.first; s < tm.first + tm.count; ++s)
        for (int c = 0; c < 3; ++c)
          F[3 * stencil_[s].node + static_cast<std::size_t>(c)] -= w * stencil_[s].weight * g[c];
      if (energy) {
        E[I] += 0.5 * fb.weight * phi;
        v[0] -= w * Y[0] * g[0];
        v[1] -= w * Y[1] * g[1];
        v[2] -= w * Y[2] * g[2];
        v[3] -= w * 0.5 * (Y[0] * g[1] + Y[1] * g[0]);
        v[4] -= w * 0.5 * (Y[0] * g[2] + Y[2] * g[0]);
        v[5] -= w * 0.5 * (Y[1] * g[2] + Y[2] * g[1]);
      }
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t c = 0; c < 3; ++c) {
        double f = 0;
        for (std::size_t u = 0; u < static_cast<std::size_t>(T); ++u) f += thread_f_[u][3 * i + c];
        out.f[3 * i + c] += f / in.vol[i];
      }
      if (energy)
        for (std::size_t u = 0; u < static_cast<std::size_t>(T); ++u) out.energy[i] += thread_e_[u][i];
      out.s0_new[i] = DBL_MAX;
    }
  }
  for (std::size_t u = 0; u < static_cast<std::size_t>(T); ++u)
    for (std::size_t c = 0; c < 6; ++c) out.virial[c] += thread_v_[6 * u + c];
}

// Term (I, b) exerts 1/2 V_I c_b N_m g on I and the opposite on J_m for every stencil node
// (compute above): pair (I, J_m) with g_pair = 1/2 c_b N_m g / V_Jm and xi = zeta_m.
void Statistical::pair_forces(const Bonds&, const ForceInput& in, const Periodicity&, PairForces& out) const {
  for (const Term& tm : terms_) {
    const std::size_t I = tm.node;
    Eigen::Vector3d Y = Eigen::Vector3d::Zero();
    for (std::size_t s = tm.first; s < tm.first + tm.count; ++s) Y += stencil_[s].weight * current(in, I, stencil_[s]);
    const body::FamilyBond& fb = family_[tm.family];
    Eigen::Vector3d g;
    ev_.energy(fb, axes_[tm.family], Y, &g);
    for (std::size_t s = tm.first; s < tm.first + tm.count; ++s) {
      const Stencil& st = stencil_[s];
      if (st.node == I) continue;  // a stencil point on I itself: no pair, no force
      const Eigen::Vector3d gp = (0.5 * fb.weight * st.weight / in.vol[st.node]) * g;
      out.add(I, st.node, gp.data(), st.zeta.data());
    }
  }
}

}  // namespace

std::unique_ptr<Model> make_statistical(const Body& body, int quadrature) {
  return std::make_unique<Statistical>(body, quadrature);
}

}  // namespace cg::pd
