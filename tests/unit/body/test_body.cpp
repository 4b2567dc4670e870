// The statistical PD body (cg::body): exactness against LAMMPS at T = 0, thermal averages of
// independent Gaussian atoms, balance of internal forces, body.h5 round trip and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>

#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::body;

namespace {

AtomSet atoms_from(const cg::testing::LammpsRef& r, const std::string& units, const std::string& pot) {
  AtomSet a;
  a.units = units;
  a.box = r.box;
  a.mean = r.x;
  a.covariance.assign(9 * r.natoms(), 0.0);
  a.mass.assign(r.natoms(), 1.0);
  a.species = r.type;
  a.potential = pot;
  a.source = "test";
  return a;
}

// The deformed positions unwrapped next to the reference ones.
std::vector<double> unwrap_near(const Box& box, const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> out(y.size());
  for (std::size_t k = 0; k < y.size() / 3; ++k) {
    const Eigen::Vector3d xr(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
    const Eigen::Vector3d d = box.minimum_image(Eigen::Vector3d(y[3 * k], y[3 * k + 1], y[3 * k + 2]) - xr);
    for (int c = 0; c < 3; ++c) out[3 * k + c] = xr[c] + d[c];
  }
  return out;
}

// T = 0 exactness: nodes at the perfect lattice, the conforming deformation moves each node to
// its atom in the jittered configuration. The PD strain energy must equal LAMMPS' potential
// energy to 1e-12 relative and the PD internal forces LAMMPS' forces to 1e-10 of the largest
// force: both evaluate the same pair sums, differences are summation-order round-off
// (~1e-15 relative per term). The horizon exceeds the cutoff by more than any relative
// displacement, so no pair can enter the cutoff from outside the family.
void check_exact(const std::string& units, const std::string& pot_toml, std::vector<std::string> lattice,
                 const std::vector<std::string>& pair, double jitter, double horizon) {
  auto perfect = lattice;
  perfect.insert(perfect.end(), pair.begin(), pair.end());
  auto jit = lattice;
  jit.push_back("displace_atoms all random " + std::to_string(jitter) + " " + std::to_string(jitter) + " " +
                std::to_string(jitter) + " 4711 units box");
  jit.insert(jit.end(), pair.begin(), pair.end());
  const auto ref0 = cg::testing::run_lammps(perfect);
  const auto ref = cg::testing::run_lammps(jit);
  BodyOptions opt;
  opt.horizon = horizon;
  const Body b = build_body(atoms_from(ref0, units, pot_toml), opt);
  const auto y = unwrap_near(ref0.box, ref0.x, ref.x);
  const auto ev = nodal_energy_forces(b, y);
  EXPECT_NEAR(ev.energy, ref.pe, 1e-12 * std::abs(ref.pe));
  double fmax = 0, worst = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < ref.f.size(); ++i) {
    fmax = std::max(fmax, std::abs(ref.f[i]));
    worst = std::max(worst, std::abs(ev.force[i] - ref.f[i]));
    sum[static_cast<int>(i % 3)] += ev.force[i];
  }
  ASSERT_GT(fmax, 0);
  EXPECT_LT(worst, 1e-10 * fmax);
  // Internal force density integrates to zero (Newton's third law of the bond pairs).
  EXPECT_LT(sum.norm(), 1e-12 * fmax * static_cast<double>(ref.natoms()));
  // Reference configuration: the body's energy there is LAMMPS' energy of the perfect crystal.
  EXPECT_NEAR(homogeneous_energy(b, Eigen::Matrix3d::Identity()), ref0.pe, 1e-12 * std::abs(ref0.pe));
}

const std::string kLj = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";

}  // namespace

TEST(body_Exactness, LjFccT0MatchesLammps) {
  check_exact("lj", kLj, cg::testing::fcc_commands("lj", 1.0, 3, 0, 0, 0, 0),
              {"pair_style lj/cut 2.5", "pair_coeff * * 1.0 1.0"}, 0.05, 2.8);
}

TEST(body_Exactness, MorseTriclinicT0MatchesLammps) {
  check_exact("metal", "style='morse'\nd0=0.3429\nalpha=1.3588\nr0=2.866\ncutoff=6.0\n",
              cg::testing::fcc_commands("metal", 3.615, 3, 0.3, 0.2, -0.1, 0),
              {"pair_style morse 6.0", "pair_coeff * * 0.3429 1.3588 2.866"}, 0.1, 6.6);
}

TEST(body_Exactness, LjShiftedTwoTypesHorizonFromCutoff) {
  // Default horizon (= cutoff at T = 0); jitter small enough that no pair crosses the cutoff
  // (fcc shells at 2.245 and 2.510 around rc = 2.4).
  check_exact("lj", "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.4\nshift=true\n",
              cg::testing::fcc_commands("lj", 1.0, 3, 0, 0, 0, 0, 2),
              {"pair_style lj/cut 2.4", "pair_coeff * * 1.0 1.0", "pair_modify shift yes"}, 0.01, 0);
}

// Linearization: the bond data (f0, C) reproduce the second-order expansion of the exact
// energy under small homogeneous deformations: |U(I+tH) - U(I) - U_lin(tH)| = O(t^3).
TEST(body_Linear, BondTensorsAreTheSecondOrderExpansion) {
  auto lat = cg::testing::fcc_commands("lj", 1.0, 3, 0, 0, 0, 0);
  lat.push_back("pair_style lj/cut 2.5");
  lat.push_back("pair_coeff * * 1.0 1.0");
  const auto ref = cg::testing::run_lammps(lat);
  const Body b = build_body(atoms_from(ref, "lj", kLj), {2.5});
  Eigen::Matrix3d H;
  H << 0.3, -0.1, 0.2, 0.05, -0.2, 0.1, 0.15, 0.0, 0.25;
  const double U0 = homogeneous_energy(b, Eigen::Matrix3d::Identity());
  double prev = 0;
  for (double t : {1e-3, 5e-4}) {
    const double err =
        std::abs(homogeneous_energy(b, Eigen::Matrix3d::Identity() + t * H) - U0 - linear_homogeneous_energy(b, t * H));
    if (prev > 0) {
      EXPECT_NEAR(prev / err, 8.0, 0.5);  // third order: halving t divides by 8
    }
    prev = err;
  }
}

// T > 0: the body's expected energy is that of independent Gaussian atoms (the product form of
// docs/theory.md §3). Monte Carlo sampling of independent atoms must agree within 4 standard errors
// (plus the Gauss-Hermite error, < 1e-6 relative here). This is not MD: real thermal motion is
// correlated between neighbours, which the product form ignores (documented in cg-body.md).
TEST(body_Thermal, GaussianAverageMatchesMonteCarlo) {
  const std::string pot = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.2\nshift=true\n";
  auto lat = cg::testing::fcc_commands("lj", 1.0, 2, 0, 0, 0, 0);
  lat.push_back("pair_style lj/cut 2.2");
  lat.push_back("pair_coeff * * 1.0 1.0");
  const auto ref = cg::testing::run_lammps(lat);
  AtomSet a = atoms_from(ref, "lj", pot);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Matrix3d> L(a.natoms());
  for (std::size_t k = 0; k < a.natoms(); ++k) {
    Eigen::Matrix3d A;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) A(r, c) = (r == c ? 0.03 : 0.0) + 0.008 * u(rng);
    L[k] = A;
    const Eigen::Matrix3d S = A * A.transpose();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) a.covariance[9 * k + 3 * r + c] = S(r, c);
  }
  BodyOptions opt;
  opt.quadrature = 7;
  const Body b = build_body(a, opt);
  const double Ub = homogeneous_energy(b, Eigen::Matrix3d::Identity(), 7);
  auto P = potential::make_potential_from_toml(pot, "test");
  std::normal_distribution<double> g;
  const int M = 20000;
  double s1 = 0, s2 = 0;
  std::vector<double> x(a.mean.size());
  for (int m = 0; m < M; ++m) {
    for (std::size_t k = 0; k < a.natoms(); ++k) {
      const Eigen::Vector3d z(g(rng), g(rng), g(rng));
      const Eigen::Vector3d d = L[k] * z;
      for (int c = 0; c < 3; ++c) x[3 * k + c] = a.mean[3 * k + c] + d[c];
    }
    const double e = potential::evaluate(*P, potential::build_neighbours(a.box, x, 2.2), a.species).energy;
    s1 += e;
    s2 += e * e;
  }
  const double mean = s1 / M, se = std::sqrt((s2 / M - mean * mean) / (M - 1));
  std::printf("body U = %.8f, Monte Carlo <E> = %.8f +- %.2e\n", Ub, mean, se);
  EXPECT_NEAR(Ub, mean, 4 * se + 1e-6 * std::abs(mean)) << "stderr " << se;
  // And it differs from the T = 0 energy by many standard errors (the test can fail).
  const double U0 = cg::testing::run_lammps(lat).pe;
  EXPECT_GT(std::abs(Ub - U0), 10 * se);
}

TEST(body_Io, RoundTripAndSchema) {
  auto lat = cg::testing::fcc_commands("metal", 3.615, 2, 0.2, 0, 0, 0.02);
  lat.push_back("pair_style morse 6.0");
  lat.push_back("pair_coeff * * 0.3429 1.3588 2.866");
  const auto ref = cg::testing::run_lammps(lat);
  const Body b = build_body(atoms_from(ref, "metal", "style='morse'\nd0=0.3429\nalpha=1.3588\nr0=2.866\ncutoff=6.0\n"));
  cg::testing::TempDir dir;
  const auto p = dir / "body.h5";
  write_body(p, b, io::make_provenance("test", {"test"}));
  const Body c = read_body(p);
  EXPECT_EQ(c.nodes(), b.nodes());
  EXPECT_EQ(c.nbonds(), b.nbonds());
  EXPECT_EQ(c.units, "metal");
  EXPECT_DOUBLE_EQ(c.horizon, 6.0);
  EXPECT_EQ(c.C, b.C);
  EXPECT_EQ(c.partner, b.partner);
  EXPECT_EQ(c.history, b.history);
  EXPECT_DOUBLE_EQ(homogeneous_energy(c, Eigen::Matrix3d::Identity()),
                   homogeneous_energy(b, Eigen::Matrix3d::Identity()));
  h5::File f = h5::File::open_read(p);
  EXPECT_EQ(f.root().attr_int("schema_version"), kBodySchemaVersion);
  // T = 0 pair body: every bond has a force table f(s) = dphi/dr (|xi|(1+s)) / (V_I V_J), and a
  // scalar micromodulus c = |xi| e^T C e (the slope of f at s = 0).
  const auto fam = f.root().read<std::int32_t>("bonds/family");
  std::vector<hsize_t> td;
  const auto st = f.root().read<double>("bonds/tables/stretch", &td);
  const auto fo = f.root().read<double>("bonds/tables/force");
  const auto cs = f.root().read<double>("bonds/micromodulus");
  ASSERT_EQ(fam.size(), b.nbonds());
  ASSERT_EQ(td.size(), 2u);
  auto P = potential::make_potential_from_toml(b.potential, "t");
  const double vv = b.volume[0] * b.volume[0];
  for (std::size_t k = 0; k < fam.size(); k += 37) {
    const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
    const std::size_t t = static_cast<std::size_t>(fam[k]), i = 100;
    const double sv = st[t * td[1] + i];
    EXPECT_NEAR(fo[t * td[1] + i], P->pair(1, 1, z.norm() * (1 + sv)).d1 / vv,
                1e-12 * std::abs(fo[t * td[1] + i]) + 1e-300);
    EXPECT_NEAR(cs[k], z.norm() * P->pair(1, 1, z.norm()).d2 / vv, 1e-10 * std::abs(cs[k]));
  }
  EXPECT_TRUE(f.root().exists("provenance"));
}

TEST(body_BadInput, HorizonBelowNodeSpacingAndBadAtoms) {
  auto lat = cg::testing::fcc_commands("lj", 1.0, 2, 0, 0, 0, 0);
  lat.push_back("pair_style lj/cut 2.5");
  lat.push_back("pair_coeff * * 1.0 1.0");
  const auto ref = cg::testing::run_lammps(lat);
  AtomSet a = atoms_from(ref, "lj", kLj);
  EXPECT_THROW(build_body(a, {1.0}), UsageError);  // nearest neighbours at 1.12
  AtomSet bad = a;
  bad.mass.pop_back();
  EXPECT_THROW(build_body(bad), Error);
  bad = a;
  bad.covariance[0] = -1;
  EXPECT_THROW(build_body(bad), Error);
  bad = a;
  bad.units = "cgs";
  EXPECT_THROW(build_body(bad), Error);
}

namespace {
// Every field of two bodies equal (doubles bitwise: HDF5 stores them exactly).
void expect_same_body(const Body& a, const Body& b) {
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.dimension, b.dimension);
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.potential, b.potential);
  EXPECT_EQ(a.history, b.history);
  EXPECT_EQ(a.embedded, b.embedded);
  EXPECT_EQ(a.horizon, b.horizon);
  EXPECT_EQ(a.temperature, b.temperature);
  EXPECT_EQ(a.node_spacing, b.node_spacing);
  EXPECT_EQ(a.grid_shape, b.grid_shape);
  EXPECT_EQ(a.grid_spacing, b.grid_spacing);
  EXPECT_EQ(a.box.lo, b.box.lo);
  EXPECT_EQ(a.box.len, b.box.len);
  EXPECT_EQ(a.box.xy, b.box.xy);
  EXPECT_EQ(a.box.xz, b.box.xz);
  EXPECT_EQ(a.box.yz, b.box.yz);
  EXPECT_EQ(a.box.periodic, b.box.periodic);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.volume, b.volume);
  EXPECT_EQ(a.mass, b.mass);
  EXPECT_EQ(a.species, b.species);
  EXPECT_EQ(a.embedding, b.embedding);
  EXPECT_EQ(a.state, b.state);
  EXPECT_EQ(a.state_modulus, b.state_modulus);
  EXPECT_EQ(a.state_stress, b.state_stress);
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.velocity, b.velocity);
  EXPECT_EQ(a.no_fail, b.no_fail);
  EXPECT_EQ(a.lattice_spacing, b.lattice_spacing);
  EXPECT_EQ(a.family_offsets, b.family_offsets);
  ASSERT_EQ(a.family.size(), b.family.size());
  for (std::size_t k = 0; k < a.family.size(); ++k) {
    const FamilyBond &p = a.family[k], &q = b.family[k];
    EXPECT_TRUE(p.xi == q.xi && p.ti == q.ti && p.tj == q.tj && p.cov == q.cov && p.weight == q.weight &&
                p.scale == q.scale && p.partner == q.partner)
        << "family bond " << k;
  }
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.partner, b.partner);
  EXPECT_EQ(a.zeta, b.zeta);
  EXPECT_EQ(a.f0, b.f0);
  EXPECT_EQ(a.C, b.C);
  EXPECT_EQ(a.family_of_bond, b.family_of_bond);
}
}  // namespace

// write_body -> read_body keeps every field of the data model, the optional node data too (ids,
// velocities, no_fail flags, lattice spacing), for a thermal two-type triclinic body.
TEST(body_Io, EveryFieldRoundTrips) {
  auto lat = cg::testing::fcc_commands("metal", 3.615, 2, 0.2, 0.1, 0, 0.02, 2);
  lat.push_back("pair_style morse 6.0");
  lat.push_back("pair_coeff * * 0.3429 1.3588 2.866");
  AtomSet a = atoms_from(cg::testing::run_lammps(lat), "metal",
                         "style='morse'\nd0=0.3429\nalpha=1.3588\nr0=2.866\ncutoff=6.0\n");
  for (std::size_t k = 0; k < a.natoms(); ++k) {
    a.covariance[9 * k] = 1e-3 * (1 + 0.01 * static_cast<double>(k));
    a.covariance[9 * k + 4] = a.covariance[9 * k + 8] = 2e-3;
  }
  a.temperature = 12.5;
  Body b = build_body(a);
  b.id.clear();
  for (std::size_t i = 0; i < b.nodes(); ++i) {
    b.id.push_back(static_cast<std::int64_t>(1000 + 3 * i));
    b.velocity.insert(b.velocity.end(), {0.1 * static_cast<double>(i), -1.5, 2e-3});
    b.no_fail.push_back(i % 3 == 0 ? 1 : 0);
  }
  b.lattice_spacing = 2.5;
  b.embedding.assign(b.nodes(), -3.25);
  b.state = true;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j <= i; ++j) b.state_modulus(i, j) = b.state_modulus(j, i) = 0.01 * (i + 1) - 0.003 * j;
  b.state_stress << 1e-3, 2e-4, 0, 2e-4, -5e-4, 0, 0, 0, 7e-4;
  cg::testing::TempDir dir;
  write_body(dir / "body.h5", b, io::make_provenance("test", {"test"}));
  const Body c = read_body(dir / "body.h5");
  expect_same_body(b, c);
  // A /state that is not finite, not symmetric or of the wrong shape is refused, naming it.
  Body plain = b;
  plain.state = false;
  write_body(dir / "plain.h5", plain, io::make_provenance("test", {"test"}));
  std::vector<double> N(81), S(9, 0.0);
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) N[static_cast<std::size_t>(9 * i + j)] = b.state_modulus(i, j);
  auto refused = [&](std::vector<double> modulus, std::vector<double> stress, std::vector<hsize_t> sdims,
                     const std::string& what) {
    std::filesystem::copy_file(dir / "plain.h5", dir / "bad.h5", std::filesystem::copy_options::overwrite_existing);
    {
      h5::File f = h5::File::open_rw(dir / "bad.h5");
      const h5::Group g = f.root().create("state");
      g.write("modulus", modulus, {9, 9});
      g.write("stress", stress, sdims);
    }
    try {
      (void)read_body(dir / "bad.h5");
      ADD_FAILURE() << what << ": accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("state"), std::string::npos) << e.what();
    }
  };
  auto nan_modulus = N, asymmetric = N;
  nan_modulus[10] = std::nan("");
  asymmetric[1] += 0.5;
  refused(nan_modulus, S, {3, 3}, "NaN modulus");
  refused(asymmetric, S, {3, 3}, "asymmetric modulus");
  refused(N, std::vector<double>(6, 0.0), {6}, "stress of shape [6]");
  S[4] = std::numeric_limits<double>::infinity();
  refused(N, S, {3, 3}, "infinite stress");
}

// permute_nodes reorders every per-node array and both CSR structures with their partner and
// family indices: reversing the node order leaves the nonlinear energy of a deformation and the
// nodal forces of a displacement unchanged (1e-12), and reversing back restores the body exactly.
TEST(body_Model, PermuteNodesKeepsTheBody) {
  const auto ref = cg::testing::run_lammps([] {
    auto c = cg::testing::fcc_commands("lj", 1.0, 2, 0, 0, 0, 0.05);
    c.push_back("pair_style lj/cut 2.0");
    c.push_back("pair_coeff * * 1.0 1.0");
    return c;
  }());
  const Body b = build_body(atoms_from(ref, "lj", "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n"));
  std::vector<std::size_t> perm(b.nodes());
  for (std::size_t k = 0; k < perm.size(); ++k) perm[k] = perm.size() - 1 - k;
  Body p = b;
  permute_nodes(p, perm);
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 1) = 0.01;
  F(2, 2) = 0.99;
  EXPECT_NEAR(homogeneous_energy(p, F), homogeneous_energy(b, F), 1e-12 * std::abs(homogeneous_energy(b, F)));
  std::vector<double> y = b.x, yp(3 * b.nodes());
  for (std::size_t k = 0; k < y.size(); ++k) y[k] += 0.01 * std::sin(static_cast<double>(k));
  for (std::size_t k = 0; k < perm.size(); ++k)
    for (std::size_t c = 0; c < 3; ++c) yp[3 * k + c] = y[3 * perm[k] + c];
  const auto fb = nodal_energy_forces(b, y), fp = nodal_energy_forces(p, yp);
  EXPECT_NEAR(fp.energy, fb.energy, 1e-12 * std::abs(fb.energy));
  for (std::size_t k = 0; k < perm.size(); ++k)
    for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(fp.force[3 * k + c], fb.force[3 * perm[k] + c], 1e-12);
  permute_nodes(p, perm);
  expect_same_body(p, b);
}
