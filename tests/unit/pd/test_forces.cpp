// Force-level tests of the PD models: invariances, momentum, and agreement with LAMMPS PERI.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "cg/pd/run.hpp"
#include "pd_util.hpp"
#include "support/testing.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::simulate;

namespace {

constexpr double a = 0.0005, rho = 2200, cPMB = 1.6863e22, delta = 0.0015001, K = 14.9e9, G = 14.9e9;

std::unique_ptr<Model> model(const std::string& name) {
  if (name == "pmb") return make_pmb(cPMB, delta, Failure{});
  if (name == "lps") return make_lps(K, G, delta, Failure{});
  if (name == "lps1") return make_lps(K, G, delta, Failure{}, false);
  if (name == "linear") return make_linear_pmb(cPMB, delta);
  return make_table({{-1.0, 0.0, 1.0}}, {{-cPMB, 0.0, cPMB}}, delta, Failure{});  // = PMB for |s| < 1
}

double max_abs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

// Typical force density of a 1% stretch, the scale the round-off tolerances refer to.
double force_scale() { return cPMB * 0.01 * a * a * a * 122; }

Options opts() {
  Options o;
  o.dt = 1e-7;
  return o;
}

}  // namespace

class pdRigidMotion : public ::testing::TestWithParam<std::string> {};

// Zero internal force under a rigid motion (translation + finite rotation for the nonlinear
// models; translation + infinitesimal rotation for the linearized one). Tolerance 1e-9 of the
// force of a 1% stretch: the bond lengths are unchanged up to round-off (~1e-16 relative), so
// stretches are ~1e-13 at most and forces ~1e-11 of that scale.
TEST_P(pdRigidMotion, ZeroForce) {
  auto sim = simulate(block(8, 7, 6, a, rho, false), model(GetParam()), opts());
  const double th = GetParam() == "linear" ? 1e-7 : 0.7;
  const double c = std::cos(th), s = std::sin(th);
  auto& x = sim->x();
  for (std::size_t i = 0; i < sim->size(); ++i) {
    const double X = x[3 * i], Y = x[3 * i + 1], Z = x[3 * i + 2];
    x[3 * i] = c * X - s * Y + 0.0123;
    x[3 * i + 1] = s * X + c * Y - 0.004;
    x[3 * i + 2] = Z + 0.002;
  }
  sim->compute_forces_only();
  EXPECT_LT(max_abs(sim->force_density()), 1e-9 * force_scale()) << GetParam();
}

// Zero force in the interior (nodes farther than 2 delta from every surface, so that for LPS also
// every neighbour has a full neighbourhood) under a linear displacement field u = H x: every
// interior node sees a centrosymmetric neighbourhood with the same stretches (and dilatations)
// for xi and -xi. Tolerance as above.
TEST_P(pdRigidMotion, LinearFieldInterior) {
  auto sim = simulate(block(18, 18, 18, a, rho, false), model(GetParam()), opts());
  const double H[3][3] = {{2e-3, 5e-4, -3e-4}, {1e-4, -1e-3, 2e-4}, {-2e-4, 3e-4, 1.5e-3}};
  auto& x = sim->x();
  const auto& x0 = sim->body().x0;
  for (std::size_t i = 0; i < sim->size(); ++i)
    for (int r = 0; r < 3; ++r) {
      double u = 0;
      for (int q = 0; q < 3; ++q) u += H[r][q] * x0[3 * i + q];
      x[3 * i + r] = x0[3 * i + r] + u;
    }
  sim->compute_forces_only();
  const double L = 18 * a, m = 2 * delta;
  std::size_t interior = 0;
  double worst = 0, surface = 0;
  for (std::size_t i = 0; i < sim->size(); ++i) {
    bool in = true;
    for (int d = 0; d < 3; ++d) in = in && x0[3 * i + d] > m && x0[3 * i + d] < L - m;
    const double f = std::hypot(sim->force_density()[3 * i], sim->force_density()[3 * i + 1], sim->force_density()[3 * i + 2]);
    if (in) { ++interior; worst = std::max(worst, f); }
    else surface = std::max(surface, f);
  }
  EXPECT_EQ(interior, 216u);
  EXPECT_GT(surface, 1e-3 * force_scale());  // the surface does feel the field: the test can fail
  EXPECT_LT(worst, 1e-9 * force_scale()) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(pdModels, pdRigidMotion, ::testing::Values("pmb", "lps", "lps1", "linear", "table"));

// Total momentum sum_i m_i v_i is conserved by the internal forces (bonds, contact) to
// round-off. Random velocities large enough to compress some bonds below 0.9 r0 (contact).
// Tolerance 1e-11 of sum_i m_i |v_i|: each step adds round-off ~1e-16 of the largest forces.
TEST(pdDynamics, MomentumConservation) {
  for (const std::string name : {"pmb", "lps"}) {
    Options o = opts();
    auto sim = simulate(block(7, 7, 7, a, rho, false), model(name), o);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g(0, 20.0);
    for (auto& v : sim->v()) v = g(rng);
    auto momentum = [&](double* scale) {
      std::array<double, 3> p{0, 0, 0};
      *scale = 0;
      for (std::size_t i = 0; i < sim->size(); ++i) {
        const double mi = sim->body().mass(i);
        for (int d = 0; d < 3; ++d) { p[d] += mi * sim->v()[3 * i + d]; *scale += mi * std::abs(sim->v()[3 * i + d]); }
      }
      return p;
    };
    double s0 = 0, s1 = 0;
    const auto p0 = momentum(&s0);
    sim->run(300);
    const auto p1 = momentum(&s1);
    for (int d = 0; d < 3; ++d) EXPECT_LT(std::abs(p1[d] - p0[d]), 1e-11 * s0) << name << " component " << d;
    EXPECT_GT(sim->contacts().pairs(), 0u);
  }
}

// Forces equal LAMMPS' (lmp subprocess, same data file, displaced configuration, dump of f) to
// 1e-10 of the largest force: both evaluate the same expressions in double precision; only the
// summation order differs (round-off ~1e-15 of the largest terms).
class pdLammpsForces : public ::testing::TestWithParam<std::string> {};

TEST_P(pdLammpsForces, Agree) {
  cg::testing::TempDir dir;
  const std::string name = GetParam();
  auto sim = simulate(block(9, 8, 7, a, rho, false), model(name), opts());
  write_lammps_data(*sim, dir / "body.data");
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.06 * a, 0.06 * a);
  std::ostringstream set;
  set.precision(17);
  for (std::size_t i = 0; i < sim->size(); ++i) {
    for (int d = 0; d < 3; ++d) sim->x()[3 * i + d] = sim->body().x0[3 * i + d] + u(rng);
    set << "set atom " << sim->body().id[i] << " x " << sim->x()[3 * i] << " y " << sim->x()[3 * i + 1] << " z "
        << sim->x()[3 * i + 2] << "\n";
  }
  dir.write("displace.in", set.str());
  std::ostringstream in;
  in.precision(17);
  in << "units si\nboundary s s s\natom_style peri\natom_modify map array\nlattice sc " << a << "\nread_data body.data\n";
  if (name == "pmb") in << "pair_style peri/pmb\npair_coeff * * " << cPMB << " " << delta << " 1e300 0\n";
  else in << "pair_style peri/lps\npair_coeff * * " << K << " " << G << " " << delta << " 1e300 0\n";
  in << "neighbor 0.0005 bin\nrun 0\ninclude displace.in\n"
     << "dump 1 all custom 1 forces.dump id fx fy fz\ndump_modify 1 format float %.17g sort id\nrun 0\n";
  dir.write("in.test", in.str());
  const auto r = cg::testing::run("cd '" + dir.path().string() + "' && lmp -in in.test -log none -screen none");
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  sim->compute_forces_only();
  std::ifstream df(dir / "forces.dump");
  std::string line;
  for (int k = 0; k < 9; ++k) std::getline(df, line);
  std::map<std::int64_t, std::array<double, 3>> lmp;
  std::int64_t id;
  double fx, fy, fz;
  while (df >> id >> fx >> fy >> fz) lmp[id] = {fx, fy, fz};
  ASSERT_EQ(lmp.size(), sim->size());
  double fmax = 0, err = 0;
  for (std::size_t i = 0; i < sim->size(); ++i) {
    const auto& L = lmp.at(sim->body().id[i]);
    for (int d = 0; d < 3; ++d) {
      fmax = std::max(fmax, std::abs(L[d]));
      err = std::max(err, std::abs(sim->force_density()[3 * i + d] - L[d]));
    }
  }
  EXPECT_GT(fmax, 0.01 * force_scale());
  EXPECT_GT(sim->contacts().pairs(), 0u);
  EXPECT_LE(err, 1e-10 * fmax) << name << ": max |f - f_lammps| = " << err << ", max |f| = " << fmax;
}

INSTANTIATE_TEST_SUITE_P(pdModels, pdLammpsForces, ::testing::Values("pmb", "lps"));

// The half-storage PMB (each bond once, forces to both ends) gives the directed loop's forces to
// 1e-12 of the largest force (same terms, different summation order), and after a run with
// breaking both schemes have broken the same bonds (both directions of each).
TEST(pdStorage, HalfEqualsDirected) {
  Failure f;
  f.s00 = 0.02;
  f.alpha = 0.25;
  Options o = opts();
  auto d = simulate(block(9, 8, 7, a, rho, false), make_pmb(cPMB, delta, f, false), o);
  auto h = simulate(block(9, 8, 7, a, rho, false), make_pmb(cPMB, delta, f, true), o);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-0.01 * a, 0.01 * a);
  for (std::size_t i = 0; i < d->size(); ++i)
    for (int c = 0; c < 3; ++c) d->x()[3 * i + c] = h->x()[3 * i + c] = d->body().x0[3 * i + c] + u(rng);
  d->compute_forces_only();
  h->compute_forces_only();
  double err = 0, fmax = 0;
  for (std::size_t k = 0; k < d->force_density().size(); ++k) {
    err = std::max(err, std::abs(d->force_density()[k] - h->force_density()[k]));
    fmax = std::max(fmax, std::abs(d->force_density()[k]));
  }
  EXPECT_GT(fmax, 0.0);
  EXPECT_LT(err, 1e-12 * fmax);
  for (auto* s : {d.get(), h.get()}) {
    std::mt19937_64 r2(8);
    std::normal_distribution<double> g(0, 30.0);
    for (auto& v : s->v()) v = g(r2);
    s->setup();
    s->run(50);
  }
  EXPECT_GT(d->bonds().broken_count(), 0u);
  EXPECT_EQ(d->bonds().broken, h->bonds().broken);
}
