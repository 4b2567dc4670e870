#include "cg/body/body.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "cg/body/state.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"

namespace cg::body {

Eigen::Matrix3d sym_from6(const std::array<double, 6>& s) {
  Eigen::Matrix3d m;
  m << s[0], s[3], s[4], s[3], s[1], s[5], s[4], s[5], s[2];
  return m;
}
std::array<double, 6> sym_to6(const Eigen::Matrix3d& m) {
  return {m(0, 0), m(1, 1), m(2, 2), 0.5 * (m(0, 1) + m(1, 0)), 0.5 * (m(0, 2) + m(2, 0)), 0.5 * (m(1, 2) + m(2, 1))};
}

double Body::total_mass() const { return std::accumulate(mass.begin(), mass.end(), 0.0); }
double Body::total_volume() const { return std::accumulate(volume.begin(), volume.end(), 0.0); }

void AtomSet::validate() const {
  const std::size_t n = mass.size();
  auto bad = [&](const std::string& what) { throw Error(source + ": " + what); };
  if (n == 0) bad("no atoms");
  if (mean.size() != 3 * n)
    bad("mean positions have " + std::to_string(mean.size() / 3) + " rows for " + std::to_string(n) + " atoms");
  if (covariance.size() != 9 * n)
    bad("covariances have " + std::to_string(covariance.size() / 9) + " rows for " + std::to_string(n) + " atoms");
  if (species.size() != n)
    bad("species has " + std::to_string(species.size()) + " entries for " + std::to_string(n) + " atoms");
  if (dimension < 1 || dimension > 3) bad("dimension must be 1, 2 or 3");
  if (!is_unit_style(units)) bad("unknown unit style '" + units + "'");
  if (potential.empty()) bad("no potential recorded");
  for (std::size_t k = 0; k < n; ++k) {
    if (!(mass[k] > 0) || !std::isfinite(mass[k])) bad("atom " + std::to_string(k) + ": mass must be positive");
    if (species[k] < 1) bad("atom " + std::to_string(k) + ": species must be a LAMMPS type >= 1");
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(mean[3 * k + c])) bad("atom " + std::to_string(k) + ": mean position is not finite");
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> S(&covariance[9 * k]);
    if (!S.allFinite() || (S - S.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1 + S.cwiseAbs().maxCoeff()))
      bad("atom " + std::to_string(k) + ": covariance is not a finite symmetric matrix");
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (S + S.transpose()));
    if (es.eigenvalues().minCoeff() < -1e-12 * (1 + S.cwiseAbs().maxCoeff()))
      bad("atom " + std::to_string(k) + ": covariance is not positive semi-definite");
  }
}

// ---------------------------------------------------------------------------------------------
// Thermal averages E_Z[phi(|y + Z|)], Z ~ N(0, S): Gauss-Hermite (probabilists') rule in the
// eigenbasis of S, one factor per direction with nonzero variance.
namespace {
void gauss_hermite(int n, std::vector<double>& z, std::vector<double>& w) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) J(k, k - 1) = J(k - 1, k) = std::sqrt(static_cast<double>(k));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(J);
  z.resize(n);
  w.resize(n);
  for (int k = 0; k < n; ++k) {
    z[k] = es.eigenvalues()(k);
    w[k] = es.eigenvectors()(0, k) * es.eigenvectors()(0, k);
  }
}

struct PairDeriv {
  double e = 0;
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
};

PairDeriv pair_at(const potential::Potential& pot, int ti, int tj, const Eigen::Vector3d& v, bool want_h) {
  PairDeriv out;
  const double r = v.norm();
  if (!(r > 0)) throw Error("bond micropotential: zero-length bond (coincident atoms)");
  const potential::Radial p = pot.pair(ti, tj, r);
  out.e = p.v;
  const Eigen::Vector3d e = v / r;
  out.g = p.d1 * e;
  if (want_h) out.h = p.d2 * e * e.transpose() + (p.d1 / r) * (Eigen::Matrix3d::Identity() - e * e.transpose());
  return out;
}
}  // namespace

BondEvaluator::BondEvaluator(const std::string& toml, int quadrature)
    : pot_(potential::make_potential_from_toml(toml, "body potential")) {
  if (quadrature < 1 || quadrature > 40) throw UsageError("quadrature: points per dimension must be in [1, 40]");
  std::vector<double> z, w;
  gauss_hermite(quadrature, z, w);
  for (std::size_t k = 0; k < z.size(); ++k) {
    nodes_.push_back(Eigen::Vector3d(z[k], 0, 0));
    weights_.push_back(w[k]);
  }
}
BondEvaluator::~BondEvaluator() = default;

BondEvaluator::Axes BondEvaluator::axes(const FamilyBond& b) {
  Axes ax;
  const Eigen::Matrix3d S = sym_from6(b.cov);
  if (S.cwiseAbs().maxCoeff() == 0) return ax;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(S);
  for (int k = 0; k < 3; ++k) {
    const double lam = es.eigenvalues()(k);
    if (lam > 1e-300) ax.v[static_cast<std::size_t>(ax.n++)] = std::sqrt(lam) * es.eigenvectors().col(k);
  }
  return ax;
}

double BondEvaluator::energy(const FamilyBond& b, const Eigen::Vector3d& y, Eigen::Vector3d* grad,
                             Eigen::Matrix3d* hess) const {
  return energy(b, axes(b), y, grad, hess);
}

double BondEvaluator::energy(const FamilyBond& b, const Axes& ax, const Eigen::Vector3d& y, Eigen::Vector3d* grad,
                             Eigen::Matrix3d* hess) const {
  const Eigen::Vector3d ys = b.scale * y;
  const bool want_h = hess != nullptr;
  PairDeriv tot;
  if (ax.n == 0) {
    tot = pair_at(*pot_, b.ti, b.tj, ys, want_h);
  } else {
    const std::size_t n = weights_.size();
    std::size_t total = 1;
    for (int a = 0; a < ax.n; ++a) total *= n;
    for (std::size_t q = 0; q < total; ++q) {
      std::size_t rest = q;
      double w = 1;
      Eigen::Vector3d v = ys;
      for (int a = 0; a < ax.n; ++a) {
        const std::size_t k = rest % n;
        rest /= n;
        w *= weights_[k];
        v += nodes_[k][0] * ax.v[static_cast<std::size_t>(a)];
      }
      const PairDeriv p = pair_at(*pot_, b.ti, b.tj, v, want_h);
      tot.e += w * p.e;
      tot.g += w * p.g;
      if (want_h) tot.h += w * p.h;
    }
  }
  if (grad) *grad = b.scale * tot.g;
  if (hess) *hess = b.scale * b.scale * tot.h;
  return tot.e;
}

// ---------------------------------------------------------------------------------------------
namespace {
double node_measure(const Box& box, int dim) {
  const Eigen::Matrix3d H = box.h();
  if (dim == 1) return H.col(0).norm();
  if (dim == 2) return H.col(0).cross(H.col(1)).norm();
  return std::abs(H.determinant());
}

Eigen::Matrix3d atom_cov(const AtomSet& a, std::size_t k) {
  Eigen::Matrix3d S;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) S(r, c) = a.covariance[9 * k + 3 * r + c];
  return 0.5 * (S + S.transpose());
}

void build_eam_bonds(const AtomSet& atoms, const potential::Potential& pot, Body& b);
}  // namespace

namespace {

void check_species(const AtomSet& atoms, const potential::Potential& pot) {
  if (pot.ntypes() <= 0) return;
  for (std::size_t k = 0; k < atoms.natoms(); ++k)
    if (atoms.species[k] > pot.ntypes())
      throw Error(atoms.source + ": atom " + std::to_string(k) + " has species " + std::to_string(atoms.species[k]) +
                  " but the potential covers " + std::to_string(pot.ntypes()) + " types");
}

double nearest(const potential::NeighbourList& l) {
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t e = 0; e < l.size(); ++e)
    d = std::min(d, Eigen::Vector3d(l.d[3 * e], l.d[3 * e + 1], l.d[3 * e + 2]).norm());
  return d;
}

// The half list of node pairs within the horizon (a chain: its springs); sets the horizon when
// it is 0 (chain: the longest spring; else cutoff (2 cutoff for EAM) + thermal margin x rel_sd).
potential::NeighbourList bond_pairs(const AtomSet& atoms, const potential::Potential& pot, double rel_sd,
                                    double thermal_margin, double& horizon) {
  const bool chain = pot.topology() == potential::Topology::chain;
  if (horizon < 0 || !std::isfinite(horizon)) throw UsageError("horizon: must be positive and finite");
  const double rc = pot.cutoff();
  if (!chain && horizon == 0) horizon = (pot.embedded() ? 2 * rc : rc) + thermal_margin * rel_sd;
  potential::NeighbourList nl;
  if (chain) {
    nl = potential::build_neighbours(atoms.box, atoms.mean, 0, potential::Topology::chain);
    double lmax = 0;
    for (std::size_t e = 0; e < nl.size(); ++e)
      lmax = std::max(lmax, Eigen::Vector3d(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]).norm());
    if (horizon == 0) horizon = lmax;
    if (horizon < lmax * (1 - 1e-12))
      throw UsageError("horizon: " + std::to_string(horizon) + " is shorter than the chain bonds (" +
                       std::to_string(lmax) + "); the body would lose springs");
  } else {
    // Unused dimensions of 1D/2D bodies carry no periodic images.
    Box nb = atoms.box;
    for (int d = atoms.dimension; d < 3; ++d) nb.periodic[d] = false;
    nl = potential::build_neighbours(nb, atoms.mean, horizon, potential::Topology::cutoff);
  }
  if (nl.size() == 0) {
    // Report the node spacing (nearest-neighbour distance) the horizon must reach.
    const double probe = std::isfinite(rc) ? std::max(rc, 2 * horizon) : 2 * horizon;
    const double dmin = nearest(potential::build_neighbours(atoms.box, atoms.mean, probe, potential::Topology::cutoff));
    throw UsageError("horizon: " + std::to_string(horizon) +
                     " is smaller than the node spacing (nearest-neighbour distance " +
                     (std::isfinite(dmin) ? std::to_string(dmin) : "> " + std::to_string(probe)) + "): no bonds");
  }
  if (!chain && horizon < rc && !pot.embedded())
    warn("cg-body: horizon " + std::to_string(horizon) + " is shorter than the potential cutoff " + std::to_string(rc) +
         ": the body drops part of the potential energy");
  return nl;
}

// The full family CSR from the half list: each pair appears at both ends, with the covariance of
// its relative position.
void build_family(const AtomSet& atoms, const potential::NeighbourList& nl, Body& b) {
  const std::size_t N = atoms.natoms();
  std::vector<std::int64_t> count(N + 1, 0);
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      ++count[i + 1];
      ++count[static_cast<std::size_t>(nl.j[e]) + 1];
    }
  for (std::size_t i = 0; i < N; ++i) count[i + 1] += count[i];
  b.family_offsets = count;
  b.family.resize(static_cast<std::size_t>(count[N]));
  std::vector<std::int64_t> fill(count.begin(), count.end() - 1);
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      const std::size_t j = static_cast<std::size_t>(nl.j[e]);
      const Eigen::Vector3d d(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]);
      const std::array<double, 6> cov = sym_to6(atom_cov(atoms, i) + atom_cov(atoms, j));
      FamilyBond fi{d, atoms.species[i], atoms.species[j], cov, 1.0 / b.volume[i], 1.0, static_cast<std::int32_t>(j)};
      FamilyBond fj{-d, atoms.species[j], atoms.species[i], cov, 1.0 / b.volume[j], 1.0, static_cast<std::int32_t>(i)};
      b.family[static_cast<std::size_t>(fill[i]++)] = fi;
      b.family[static_cast<std::size_t>(fill[j]++)] = fj;
    }
}

// Pair bodies: the node-pair bonds carry the family bonds one to one, linearized.
void carry_family_bonds(Body& b, int quadrature) {
  b.offsets = b.family_offsets;
  const std::size_t nnz = b.family.size();
  b.partner.resize(nnz);
  b.zeta.resize(3 * nnz);
  b.family_of_bond.resize(nnz);
  for (std::size_t e = 0; e < nnz; ++e) {
    b.partner[e] = b.family[e].partner;
    for (int c = 0; c < 3; ++c) b.zeta[3 * e + c] = b.family[e].xi[c];
    b.family_of_bond[e] = static_cast<std::int64_t>(e);
  }
  linearize_carried_bonds(b, quadrature);
}

}  // namespace

Body build_body(const AtomSet& atoms, const BodyOptions& opt) {
  atoms.validate();
  auto pot = potential::make_potential_from_toml(atoms.potential, atoms.source + ": potential");
  check_species(atoms, *pot);
  const std::size_t N = atoms.natoms();
  Body b;
  b.units = atoms.units;
  b.dimension = atoms.dimension;
  b.box = atoms.box;
  b.potential = atoms.potential;
  b.embedded = pot->embedded();
  b.temperature = atoms.temperature;
  b.kind = "atomistic";
  // Largest standard deviation of a relative position (sets the default thermal margin).
  double smax2 = 0;
  for (std::size_t k = 0; k < N; ++k) smax2 = std::max(smax2, atom_cov(atoms, k).eigenvalues().real().maxCoeff());
  const double rel_sd = std::sqrt(2 * smax2);
  double horizon = opt.horizon;
  const potential::NeighbourList nl = bond_pairs(atoms, *pot, rel_sd, opt.thermal_margin, horizon);
  b.horizon = horizon;
  b.x = atoms.mean;
  b.mass = atoms.mass;
  b.species = atoms.species;
  b.volume.assign(N, node_measure(atoms.box, atoms.dimension) / static_cast<double>(N));
  build_family(atoms, nl, b);
  if (b.embedded)
    build_eam_bonds(atoms, *pot, b);
  else
    carry_family_bonds(b, opt.quadrature);
  std::ostringstream h;
  h << "cg-body: atomistic statistical body of " << N << " atoms, " << b.nbonds() << " bonds, horizon " << horizon
    << ", potential " << pot->style() << (rel_sd > 0 ? ", Gaussian thermal averaging" : ", exact positions (T = 0)");
  b.history.push_back(h.str());
  // EAM: the bonds' f0 carry the whole reference stress (the central pair decomposition).
  if (b.embedded && opt.state_term && b.dimension == 3) add_state_term(b, bond_reference_stress(b));
  return b;
}

void linearize_carried_bonds(Body& b, int quadrature) {
  if (b.embedded) return;
  BondEvaluator ev(b.potential, quadrature);
  const std::size_t nnz = b.nbonds();
  b.f0.assign(3 * nnz, 0.0);
  b.C.assign(9 * nnz, 0.0);
  const std::size_t N = b.nodes();
#pragma omp parallel for schedule(dynamic, 16)
  for (std::size_t i = 0; i < N; ++i)
    for (auto e = static_cast<std::size_t>(b.offsets[i]); e < static_cast<std::size_t>(b.offsets[i + 1]); ++e) {
      const std::int64_t f = b.family_of_bond[e];
      if (f < 0) continue;
      const FamilyBond& fb = b.family[static_cast<std::size_t>(f)];
      Eigen::Vector3d g;
      Eigen::Matrix3d H;
      ev.energy(fb, fb.xi, &g, &H);
      const double w = fb.weight / b.volume[static_cast<std::size_t>(b.partner[e])];
      for (int r = 0; r < 3; ++r) {
        b.f0[3 * e + r] = w * g[r];
        for (int c = 0; c < 3; ++c) b.C[9 * e + 3 * r + c] = w * H(r, c);
      }
    }
}

double homogeneous_energy(const Body& b, const Eigen::Matrix3d& F, int quadrature) {
  const std::size_t N = b.nodes();
  if (b.embedded) {
    if (b.kind != "atomistic")
      throw Error("homogeneous_energy: a " + b.kind + " EAM body has only its linearized bond description");
    auto pot = potential::make_potential_from_toml(b.potential, "body potential");
    std::vector<double> y(3 * N);
    for (std::size_t i = 0; i < N; ++i) {
      const Eigen::Vector3d yi = F * Eigen::Vector3d(b.x[3 * i], b.x[3 * i + 1], b.x[3 * i + 2]);
      for (int c = 0; c < 3; ++c) y[3 * i + c] = yi[c];
    }
    Box box = Box::from_h(F * b.box.h(), b.box.lo);
    box.periodic = b.box.periodic;
    const auto nl = potential::build_neighbours(box, y, pot->cutoff());
    return potential::evaluate(*pot, nl, b.species).energy;
  }
  BondEvaluator ev(b.potential, quadrature);
  std::vector<double> e(N, 0.0);
#pragma omp parallel for schedule(dynamic, 16)
  for (std::size_t i = 0; i < N; ++i) {
    double s = 0;
    for (auto f = static_cast<std::size_t>(b.family_offsets[i]); f < static_cast<std::size_t>(b.family_offsets[i + 1]);
         ++f) {
      const FamilyBond& fb = b.family[f];
      s += fb.weight * ev.energy(fb, F * fb.xi);
    }
    e[i] = 0.5 * b.volume[i] * s;
  }
  return std::accumulate(e.begin(), e.end(), 0.0);
}

double linear_homogeneous_energy(const Body& b, const Eigen::Matrix3d& H) {
  const std::size_t N = b.nodes();
  std::vector<double> e(N, 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < N; ++i) {
    double s = 0;
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
      const Eigen::Vector3d eta = H * z;
      const Eigen::Map<const Eigen::Vector3d> f0(&b.f0[3 * k]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * k]);
      s += b.volume[static_cast<std::size_t>(b.partner[k])] * (f0.dot(eta) + 0.5 * eta.dot(C * eta));
    }
    e[i] = 0.5 * b.volume[i] * s;
  }
  double u = std::accumulate(e.begin(), e.end(), 0.0);
  if (b.state) {
    Eigen::Matrix<double, 9, 1> h;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) h[3 * i + j] = H(i, j);
    u += b.total_volume() * ((b.state_stress.array() * H.array()).sum() + 0.5 * h.dot(b.state_modulus * h));
  }
  return u;
}

Eigen::Matrix<double, 9, 9> elastic_tensor(const Body& b) {
  Eigen::Matrix<double, 9, 9> c = bond_elastic_tensor(b);
  if (b.state) c += b.state_modulus;
  return c;
}

NodalEvaluation nodal_energy_forces(const Body& b, const std::vector<double>& y, const Eigen::Matrix3d& Fbox,
                                    int quadrature) {
  const std::size_t N = b.nodes();
  if (y.size() != 3 * N) throw Error("nodal_energy_forces: positions have the wrong size");
  for (const auto f : b.family_of_bond)
    if (f < 0)
      throw Error("nodal_energy_forces: the body's bonds do not carry full micropotentials (" + b.kind + " body)");
  if (b.embedded) throw Error("nodal_energy_forces: EAM bodies carry linearized bonds only");
  BondEvaluator ev(b.potential, quadrature);
  NodalEvaluation out;
  out.force.assign(3 * N, 0.0);
  double U = 0;
  for (std::size_t i = 0; i < N; ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const std::size_t j = static_cast<std::size_t>(b.partner[k]);
      const FamilyBond& fb = b.family[static_cast<std::size_t>(b.family_of_bond[k])];
      const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
      const Eigen::Vector3d dx(b.x[3 * j] - b.x[3 * i], b.x[3 * j + 1] - b.x[3 * i + 1],
                               b.x[3 * j + 2] - b.x[3 * i + 2]);
      const Eigen::Vector3d dy(y[3 * j] - y[3 * i], y[3 * j + 1] - y[3 * i + 1], y[3 * j + 2] - y[3 * i + 2]);
      const Eigen::Vector3d def = dy + Fbox * (z - dx);
      Eigen::Vector3d g;
      const double w = 0.5 * b.volume[i] * fb.weight;
      U += w * ev.energy(fb, def, &g);
      for (int c = 0; c < 3; ++c) {
        out.force[3 * i + c] += w * g[c];
        out.force[3 * j + c] -= w * g[c];
      }
    }
  out.energy = U;
  return out;
}

// ---------------------------------------------------------------------------------------------
// EAM: linearized bonds from the analytic force constants of E = sum_i F(rho_i) + 1/2 sum phi.
namespace {
struct Entry {
  std::int32_t j;
  Eigen::Vector3d d;  // x_j(image) - x_i
};

// Full neighbour lists within the cutoff from the half list.
std::vector<std::vector<Entry>> full_lists(const potential::NeighbourList& half, std::size_t N) {
  std::vector<std::vector<Entry>> nb(N);
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = half.offset[i]; e < half.offset[i + 1]; ++e) {
      const Eigen::Vector3d d(half.d[3 * e], half.d[3 * e + 1], half.d[3 * e + 2]);
      nb[i].push_back({half.j[e], d});
      nb[static_cast<std::size_t>(half.j[e])].push_back({static_cast<std::int32_t>(i), -d});
    }
  return nb;
}

// The bonds are the family entries (partners within the horizon, >= 2 rc by default); finds the
// bond i -> j of vector d among them.
class BondLocator {
 public:
  BondLocator(Body& b, double rc) : b_(b), rc_(rc), tol_(1e-8 * rc), index_(b.nodes()) {
    const std::size_t nnz = b.family.size();
    b.offsets = b.family_offsets;
    b.partner.resize(nnz);
    b.zeta.resize(3 * nnz);
    b.family_of_bond.assign(nnz, -1);
    b.f0.assign(3 * nnz, 0.0);
    b.C.assign(9 * nnz, 0.0);
    for (std::size_t i = 0; i < b.nodes(); ++i)
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
        b.partner[k] = b.family[k].partner;
        for (int c = 0; c < 3; ++c) b.zeta[3 * k + c] = b.family[k].xi[c];
        index_[i][b.partner[k]].push_back(k);
      }
  }
  std::size_t find(std::size_t i, std::int32_t j, const Eigen::Vector3d& d) const {
    auto it = index_[i].find(j);
    if (it != index_[i].end())
      for (const std::size_t k : it->second)
        if ((b_.family[k].xi - d).norm() < tol_) return k;
    throw UsageError("horizon: " + std::to_string(b_.horizon) +
                     " is shorter than the EAM force-constant range (2 x cutoff = " + std::to_string(2 * rc_) + ")");
  }

 private:
  const Body& b_;
  double rc_, tol_;
  std::vector<std::unordered_map<std::int32_t, std::vector<std::size_t>>> index_;
};

Eigen::Matrix3d hess_radial(const potential::Radial& f, const Eigen::Vector3d& d) {
  const double r = d.norm();
  const Eigen::Vector3d e = d / r;
  return Eigen::Matrix3d(f.d2 * e * e.transpose() + (f.d1 / r) * (Eigen::Matrix3d::Identity() - e * e.transpose()));
}

// Phi_IJ per bond: the 3x3 blocks d^2E/dy_I dy_J of the EAM energy (pair, F' rho'' and F'' terms).
std::vector<Eigen::Matrix3d> eam_force_constants(const AtomSet& atoms, const potential::Potential& pot,
                                                 const std::vector<std::vector<Entry>>& nb,
                                                 const potential::Evaluation& ev, const BondLocator& loc,
                                                 std::size_t nnz) {
  std::vector<Eigen::Matrix3d> Phi(nnz, Eigen::Matrix3d::Zero());
  auto add = [&](std::size_t i, std::int32_t j, const Eigen::Vector3d& d, const Eigen::Matrix3d& m) {
    Phi[loc.find(i, j, d)] += m;
  };
  for (std::size_t i = 0; i < atoms.natoms(); ++i) {
    const int ti = atoms.species[i];
    const double Fp = ev.fp[i];
    const double Fpp = pot.embedding(ti, ev.rho[i]).d2;
    // G_i = sum_k rho_{k->i}'(r) e_ik: d rho_i / d y_i = -G_i, d rho_i / d y_k = rho' e_ik
    Eigen::Vector3d G = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> gk(nb[i].size());
    for (std::size_t a = 0; a < nb[i].size(); ++a) {
      const auto& en = nb[i][a];
      const double r = en.d.norm();
      gk[a] = pot.density(ti, atoms.species[static_cast<std::size_t>(en.j)], r).d1 * en.d / r;
      G += gk[a];
    }
    for (std::size_t a = 0; a < nb[i].size(); ++a) {
      const auto& ea = nb[i][a];
      const int tj = atoms.species[static_cast<std::size_t>(ea.j)];
      // Pair and F' terms of the direct bond (i, j): d^2/dy_i dy_j of phi(|y_j-y_i|) + F'(rho_i) rho(|y_j - y_i|)
      const Eigen::Matrix3d Hd = hess_radial(pot.pair(ti, tj, ea.d.norm()), ea.d);
      const Eigen::Matrix3d Hr = hess_radial(pot.density(ti, tj, ea.d.norm()), ea.d);
      // pair: each ordered entry gets half of -H_phi (the pair is listed at both ends)
      add(i, ea.j, ea.d, -0.5 * Hd - Fp * Hr);  // i -> j
      add(static_cast<std::size_t>(ea.j), static_cast<std::int32_t>(i), -ea.d,
          (-0.5 * Hd - Fp * Hr).transpose());  // j -> i
      // F'' terms with i as the embedded atom: i-j cross term (i = a, j = b and reverse)
      const Eigen::Matrix3d cross = Fpp * (-G) * gk[a].transpose();  // d rho_i/dy_i ⊗ d rho_i/dy_j
      add(i, ea.j, ea.d, cross);
      add(static_cast<std::size_t>(ea.j), static_cast<std::int32_t>(i), -ea.d, cross.transpose());
      // common-neighbour terms: j, k both neighbours of i
      for (std::size_t c = 0; c < nb[i].size(); ++c) {
        if (c == a) continue;
        const auto& ec = nb[i][c];
        add(static_cast<std::size_t>(ea.j), ec.j, ec.d - ea.d, Fpp * gk[a] * gk[c].transpose());
      }
    }
  }
  return Phi;
}

void build_eam_bonds(const AtomSet& atoms, const potential::Potential& pot, Body& b) {
  const std::size_t N = atoms.natoms();
  for (std::size_t k = 0; k < 9 * N; ++k)
    if (atoms.covariance[k] != 0)
      throw UsageError(atoms.source +
                       ": EAM bodies are built from exact positions only (T = 0 statistics); "
                       "thermal averaging of the multibody embedding term is not implemented");
  const double rc = pot.cutoff();
  const auto half = potential::build_neighbours(atoms.box, atoms.mean, rc);
  const auto ev = potential::evaluate(pot, half, atoms.species);
  const BondLocator loc(b, rc);
  const std::vector<Eigen::Matrix3d> Phi =
      eam_force_constants(atoms, pot, full_lists(half, N), ev, loc, b.family.size());
  // Bond data per unit volume squared: C = -sym(Phi)/(V_I V_J); f0 from the central decomposition.
  for (std::size_t i = 0; i < N; ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const double vv = b.volume[i] * b.volume[static_cast<std::size_t>(b.partner[k])];
      const Eigen::Matrix3d Cs = -0.5 * (Phi[k] + Phi[k].transpose()) / vv;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) b.C[9 * k + 3 * r + c] = Cs(r, c);
    }
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = half.offset[i]; e < half.offset[i + 1]; ++e) {
      const Eigen::Vector3d d(half.d[3 * e], half.d[3 * e + 1], half.d[3 * e + 2]);
      const Eigen::Vector3d g = ev.dedr[e] * d / d.norm();
      const std::int32_t j = half.j[e];
      const std::size_t kij = loc.find(i, j, d);
      const std::size_t kji = loc.find(static_cast<std::size_t>(j), static_cast<std::int32_t>(i), -d);
      const double vv = b.volume[i] * b.volume[static_cast<std::size_t>(j)];
      for (int c = 0; c < 3; ++c) {
        b.f0[3 * kij + c] = g[c] / vv;
        b.f0[3 * kji + c] = -g[c] / vv;
      }
    }
  b.embedding.resize(N);
  for (std::size_t i = 0; i < N; ++i) b.embedding[i] = pot.embedding(atoms.species[i], ev.rho[i]).v;
}

}  // namespace

}  // namespace cg::body
