// The many-body state term of a linear-bond body in the engine (model linear_tensor,
// libcg/src/pd/state_term.hpp, cg/body/state.hpp), on EAM copper bodies (Cu_u3).
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cg/body/body.hpp"
#include "cg/body/state.hpp"
#include "pd_util.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::pd;

namespace {
const std::string kFile = "/usr/share/lammps/potentials/Cu_u3.eam";
constexpr double kA = 3.615;

std::vector<std::string> copper(int cells, double jitter) {
  auto c = cg::testing::fcc_commands("metal", kA, cells, 0, 0, 0, jitter);
  c.push_back("pair_style eam");
  c.push_back("pair_coeff * * " + kFile);
  return c;
}

Body copper_body(int cells, double jitter) {
  const auto ref = cg::testing::run_lammps(copper(cells, jitter));
  cg::body::AtomSet a;
  a.units = "metal";
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 63.546);
  a.species = ref.type;
  a.potential = "style='eam'\nfile='" + kFile + "'\n";
  return cg::body::build_body(a);
}

// The same crystal as a free block: the bonds through the periodic boundary dropped, the box
// not periodic (the state term's N and sigma_s kept: the same material). Nodes near the faces
// then have unbalanced families, where the state term acts.
Body free_block(const Body& p) {
  Body b = p;
  b.box.periodic = {false, false, false};
  b.offsets.assign(1, 0);
  b.partner.clear();
  b.zeta.clear();
  b.f0.clear();
  b.C.clear();
  b.family_of_bond.clear();
  b.family.clear();
  b.family_offsets.clear();
  for (std::size_t i = 0; i < p.nodes(); ++i) {
    for (auto k = static_cast<std::size_t>(p.offsets[i]); k < static_cast<std::size_t>(p.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(p.partner[k]);
      double off = 0;
      for (std::size_t d = 0; d < 3; ++d) off += std::abs(p.x[3 * j + d] - p.x[3 * i + d] - p.zeta[3 * k + d]);
      if (off > 1e-9) continue;
      b.partner.push_back(p.partner[k]);
      b.zeta.insert(b.zeta.end(), &p.zeta[3 * k], &p.zeta[3 * k] + 3);
      b.f0.insert(b.f0.end(), &p.f0[3 * k], &p.f0[3 * k] + 3);
      b.C.insert(b.C.end(), &p.C[9 * k], &p.C[9 * k] + 9);
      b.family_of_bond.push_back(-1);
    }
    b.offsets.push_back(static_cast<std::int64_t>(b.partner.size()));
  }
  return b;
}

Body without_state(Body b) {
  b.state = false;
  return b;
}

std::unique_ptr<Simulation> simulation(const Body& b) {
  Options o;
  o.dt = 1e-3;
  o.contact = false;
  return cg::pd::test::simulate(b, make_linear_tensor(Failure{}, b), o);
}

// The state energy summed from its definition (cg/body/state.hpp) over the body's own bonds,
// for node positions y (same node order as b): sum_I V_I (sigma_s : G_I + 1/2 G_I : N : G_I).
double direct_state_energy(const Body& b, const std::vector<double>& y) {
  double U = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero(), A = Eigen::Matrix3d::Zero();
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(b.partner[k]);
      const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
      Eigen::Vector3d eta;
      for (int d = 0; d < 3; ++d) eta[d] = (y[3 * j + d] - b.x[3 * j + d]) - (y[3 * i + d] - b.x[3 * i + d]);
      M += b.volume[j] * z * z.transpose();
      A += b.volume[j] * eta * z.transpose();
    }
    const Eigen::Matrix3d G = A * M.inverse();
    Eigen::Matrix<double, 9, 1> g;
    for (int p = 0; p < 3; ++p)
      for (int q = 0; q < 3; ++q) g[3 * p + q] = G(p, q);
    U += b.volume[i] * ((b.state_stress.array() * G.array()).sum() + 0.5 * g.dot(b.state_modulus * g));
  }
  return U;
}
}  // namespace

// A free block of crystal with jittered atoms (near the faces and, weakly, everywhere the
// families are not centrosymmetric, so the state term acts): the engine's energy is the bonds' plus the state term
// summed from its definition (1e-10), the forces are minus its gradient by central differences (1e-8 of the largest:
// the energy is quadratic, the differences exact but for round-off), and a rigid translation changes no force (1e-12).
// The state forces are ~8e-4 of the largest force (the faces' unbalanced reference forces dominate it), 1e5 times the
// gradient check's bound: it sees their errors.
TEST(pdStateTerm, ForcesAreTheGradientOfTheEnergy) {
  const Body b = free_block(copper_body(3, 0.05));
  ASSERT_TRUE(b.state);
  auto sim = simulation(b), bare = simulation(without_state(b));
  const Body& body = sim->body();
  const std::size_t n = sim->size();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.01, 0.01);
  for (std::size_t k = 0; k < 3 * n; ++k) sim->x()[k] = bare->x()[k] = body.x[k] + u(rng);
  sim->compute_forces_only();
  bare->compute_forces_only();
  std::vector<double> F(3 * n);
  double fmax = 0, smax = 0;
  for (std::size_t k = 0; k < 3 * n; ++k) {
    F[k] = sim->force_density()[k] * body.volume[k / 3];
    fmax = std::max(fmax, std::abs(F[k]));
    smax = std::max(smax, std::abs(F[k] - bare->force_density()[k] * body.volume[k / 3]));
  }
  ASSERT_GT(fmax, 0.0);
  EXPECT_GT(smax, 1e-4 * fmax);
  const double Us = sim->thermo().potential - bare->thermo().potential;
  const double Ud = direct_state_energy(body, sim->x());
  EXPECT_NEAR(Us, Ud, 1e-10 * std::abs(sim->thermo().potential));
  EXPECT_LT(cg::pd::test::gradient_error(*sim, F, cg::pd::test::every(5, n), 1e-4), 1e-8 * fmax);
  for (std::size_t k = 0; k < 3 * n; ++k) sim->x()[k] += (k % 3 == 0 ? 0.3 : k % 3 == 1 ? -0.2 : 0.1);
  sim->compute_forces_only();
  double dmax = 0;
  for (std::size_t k = 0; k < 3 * n; ++k)
    dmax = std::max(dmax, std::abs(sim->force_density()[k] * body.volume[k / 3] - F[k]));
  EXPECT_LT(dmax, 1e-12 * fmax);
}

// A perfect periodic crystal: every node's family is centrosymmetric, so the state term (a null
// Lagrangian, antisymmetric in the gradient indices) adds no force for any displacement field:
// the phonons are the bonds' alone. Random displacements: the state forces evaluated in full
// (the pair forces of the stress path, which never skip the term) below 1e-12 of the bond
// forces (round-off), and zero energy (1e-12 of the bonds'). The engine knows the crystal is
// balanced (and skips the term in force-only passes); the jittered block is not.
TEST(pdStateTerm, LeavesEveryPhononOfAPeriodicCrystal) {
  const Body b = copper_body(3, 0);
  ASSERT_TRUE(b.state);
  auto sim = simulation(b), bare = simulation(without_state(b));
  const std::size_t n = sim->size();
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> u(-0.02, 0.02);
  for (std::size_t k = 0; k < 3 * n; ++k) sim->x()[k] = bare->x()[k] = sim->body().x[k] + u(rng);
  const auto fs = pair_force_density(sim->pair_forces(), sim->body().volume.data(), n);
  const auto fb = pair_force_density(bare->pair_forces(), bare->body().volume.data(), n);
  double fmax = 0, dmax = 0;
  for (std::size_t k = 0; k < 3 * n; ++k) {
    fmax = std::max(fmax, std::abs(fb[k]));
    dmax = std::max(dmax, std::abs(fs[k] - fb[k]));
  }
  ASSERT_GT(fmax, 0.0);
  EXPECT_LT(dmax, 1e-12 * fmax);
  // Force-only passes skip the term here: the engine's forces are the bonds' bit for bit.
  sim->compute_forces_only();
  bare->compute_forces_only();
  EXPECT_EQ(sim->force_density(), bare->force_density());
  const double Ub = bare->thermo().potential;
  EXPECT_NEAR(sim->thermo().potential, Ub, 1e-12 * std::abs(Ub));
}

// Box strains of the periodic crystal against LAMMPS itself: the engine's stress change under
// e_xx = +-1e-4 (stretch_box) equals the change of LAMMPS' pressure tensor for the same crystal
// (change_box ... remap), d sigma_xx / de = C11 and d sigma_yy / de = C12 (+ stress terms, the
// same in both), within 2e-4 of C11 (the Cauchy-vs-Piola and e^2 terms, ~1e-4 for a reference
// stress ~1e-3 C11). Without the state term the bonds' d sigma_yy / de is the Cauchy-like
// (C12 + C44)/2, about 20 % of C12 off: shown, and it fails the bound.
TEST(pdStateTerm, BoxStrainStressIsLammps) {
  const Body b = copper_body(3, 0);
  const double e = 1e-4;
  auto lammps = [&](double s) {
    auto c = copper(3, 0);
    char buf[96];
    std::snprintf(buf, sizeof buf, "change_box all x scale %.17g remap", 1 + s);
    c.push_back(buf);
    const auto r = cg::testing::run_lammps(c);
    return std::array<double, 2>{-r.p[0], -0.5 * (r.p[1] + r.p[2])};  // sigma_xx, sigma_yy (bar)
  };
  auto engine = [&](const Body& body, double s) {
    auto sim = simulation(body);
    sim->stretch_box({1 + s, 1, 1});
    const auto t = sim->thermo();
    return std::array<double, 2>{t.stress[0], 0.5 * (t.stress[1] + t.stress[2])};
  };
  const auto lp = lammps(e), lm = lammps(-e);
  const double C11 = (lp[0] - lm[0]) / (2 * e), C12 = (lp[1] - lm[1]) / (2 * e);
  const auto sp = engine(b, e), sm = engine(b, -e);
  const double c11 = (sp[0] - sm[0]) / (2 * e), c12 = (sp[1] - sm[1]) / (2 * e);
  const Body bare = without_state(b);
  const auto bp = engine(bare, e), bm = engine(bare, -e);
  const double b12 = (bp[1] - bm[1]) / (2 * e);
  std::printf("Cu_u3 [GPa]: LAMMPS C11 %.4f C12 %.4f | engine %.4f %.4f | bonds alone C12 %.4f\n", C11 * 1e-4,
              C12 * 1e-4, c11 * 1e-4, c12 * 1e-4, b12 * 1e-4);
  EXPECT_NEAR(c11, C11, 2e-4 * C11);
  EXPECT_NEAR(c12, C12, 2e-4 * C11);
  EXPECT_GT(std::abs(b12 - C12), 0.1 * C12);
}

namespace {
// A free simple-cubic block of n^3 nodes (spacing 1, unit volumes) with bonds to the 18 nearest
// and next-nearest neighbours (C = isotropic springs), and a state term with an antisymmetric
// (null Lagrangian) modulus N and a reference stress: large enough (n = 14: 2744 nodes) for the
// engine's passes to run on several threads.
Body threaded_block(int n) {
  Body b = cg::pd::test::block(n, n, n, 1.0, 1.0, false, "lj");
  std::vector<std::int64_t> off{0};
  std::vector<std::int32_t> partners;
  std::vector<double> xi;
  auto at = [n](int i, int j, int k) { return i + n * (j + n * k); };
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const int m = std::abs(di) + std::abs(dj) + std::abs(dk);
              if (m == 0 || m == 3) continue;
              if (i + di < 0 || i + di >= n || j + dj < 0 || j + dj >= n || k + dk < 0 || k + dk >= n) continue;
              partners.push_back(at(i + di, j + dj, k + dk));
              xi.insert(xi.end(), {double(di), double(dj), double(dk)});
            }
        off.push_back(static_cast<std::int64_t>(partners.size()));
      }
  cg::pd::test::set_bonds(b, off, partners, xi);
  b.state = true;
  for (int i = 0; i < 3; ++i)  // kappa/2 (delta_ij delta_kl - delta_il delta_kj), kappa = 0.8
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l)
          b.state_modulus(3 * i + j, 3 * k + l) = 0.4 * ((i == j && k == l) - (i == l && k == j));
  b.state_stress << 0.01, 0.002, 0, 0.002, -0.005, 0, 0, 0, 0.003;
  return b;
}
}  // namespace

// The state term's passes on several threads (per-thread accumulators, bodies above
// kOmpMinNodes): a free 14^3 block with random displacements gives the same forces and energy on
// 2 threads as on 1 (1e-12 of the largest: only the order of the sums differs), and its forces
// are minus the energy's gradient there too (1e-8, as above). Under the tsan preset this is the
// test that runs those passes threaded.
TEST(pdStateTerm, ThreadedPassesEqualOneThread) {
  const Body b = threaded_block(14);
  ASSERT_GE(b.nodes(), kOmpMinNodes);
  const int saved = omp_get_max_threads();
  auto run = [&](int threads, std::vector<double>* F) {
    omp_set_num_threads(threads);
    auto sim = simulation(b);
    std::mt19937_64 rng(8);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    for (std::size_t k = 0; k < 3 * sim->size(); ++k) sim->x()[k] = sim->body().x[k] + u(rng);
    sim->compute_forces_only();
    *F = sim->force_density();
    return sim;
  };
  std::vector<double> F1, F2;
  const auto one = run(1, &F1);
  const auto two = run(2, &F2);
  const double U1 = one->thermo().potential, U2 = two->thermo().potential;
  double fmax = 0, dmax = 0;
  for (std::size_t k = 0; k < F1.size(); ++k) {
    fmax = std::max(fmax, std::abs(F1[k]));
    dmax = std::max(dmax, std::abs(F1[k] - F2[k]));
  }
  ASSERT_GT(fmax, 0.0);
  EXPECT_LT(dmax, 1e-12 * fmax);
  EXPECT_NEAR(U1, U2, 1e-12 * std::abs(U1));
  // Gradient on 2 threads, a few coordinates near a face and in the interior.
  std::vector<double> F2v(F2.size());
  for (std::size_t k = 0; k < F2.size(); ++k) F2v[k] = F2[k] * two->body().volume[k / 3];
  const double err = cg::pd::test::gradient_error(*two, F2v, {0, 4, 3 * two->size() / 2, 3 * two->size() - 1}, 1e-4);
  omp_set_num_threads(saved);
  EXPECT_LT(err, 1e-8 * fmax);
}
