// Force-level tests of the PD models: invariances, momentum, and agreement with LAMMPS PERI.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/pd/run.hpp"
#include "pd_util.hpp"
#include "support/testing.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::set_bonds;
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
  const auto& x0 = sim->body().x;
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
    const double f =
        std::hypot(sim->force_density()[3 * i], sim->force_density()[3 * i + 1], sim->force_density()[3 * i + 2]);
    if (in) {
      ++interior;
      worst = std::max(worst, f);
    } else
      surface = std::max(surface, f);
  }
  EXPECT_EQ(interior, 216u);
  EXPECT_GT(surface, 1e-3 * force_scale());  // the surface does feel the field: the test can fail
  EXPECT_LT(worst, 1e-9 * force_scale()) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(pdModels, pdRigidMotion, ::testing::Values("pmb", "lps", "lps1", "linear", "table"));

// Total momentum sum_i m_i v_i is conserved by the internal forces (bonds, contact) to
// round-off. Random velocities large enough (strains ~ v / c_sound ~ 0.1) to compress some
// bonds below 0.9 r0 (contact).
// Tolerance 1e-11 of sum_i m_i |v_i|: each step adds round-off ~1e-16 of the largest forces.
TEST(pdDynamics, MomentumConservation) {
  for (const std::string name : {"pmb", "lps"}) {
    Options o = opts();
    auto sim = simulate(block(7, 7, 7, a, rho, false), model(name), o);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> g(0, 300.0);
    for (auto& v : sim->v()) v = g(rng);
    auto momentum = [&](double* scale) {
      std::array<double, 3> p{0, 0, 0};
      *scale = 0;
      for (std::size_t i = 0; i < sim->size(); ++i) {
        const double mi = sim->body().mass[i];
        for (int d = 0; d < 3; ++d) {
          p[d] += mi * sim->v()[3 * i + d];
          *scale += mi * std::abs(sim->v()[3 * i + d]);
        }
      }
      return p;
    };
    double s0 = 0, s1 = 0;
    const auto p0 = momentum(&s0);
    std::size_t touching = 0;  // most pairs in contact at once
    for (int s = 0; s < 300; ++s) {
      sim->run(1);
      touching = std::max(touching, sim->contact_pairs());
    }
    const auto p1 = momentum(&s1);
    for (int d = 0; d < 3; ++d) EXPECT_LT(std::abs(p1[d] - p0[d]), 1e-11 * s0) << name << " component " << d;
    EXPECT_GT(touching, 0u) << name;
  }
}

// Runs lmp (subprocess) on the simulation's body at its current positions x (data file written
// from x0, then `set atom` to x) and returns the largest |f - f_lammps| and the largest |f_lammps|
// over all components.
std::pair<double, double> lammps_force_error(Simulation& sim, const std::string& name) {
  cg::testing::TempDir dir;
  write_lammps_data(sim, dir / "body.data");
  std::ostringstream set;
  set.precision(17);
  for (std::size_t i = 0; i < sim.size(); ++i)
    set << "set atom " << sim.body().id[i] << " x " << sim.x()[3 * i] << " y " << sim.x()[3 * i + 1] << " z "
        << sim.x()[3 * i + 2] << "\n";
  dir.write("displace.in", set.str());
  std::ostringstream in;
  in.precision(17);
  in << "units si\nboundary s s s\natom_style peri\natom_modify map array\nlattice sc " << a
     << "\nread_data body.data\n";
  if (name == "pmb")
    in << "pair_style peri/pmb\npair_coeff * * " << cPMB << " " << delta << " 1e300 0\n";
  else
    in << "pair_style peri/lps\npair_coeff * * " << K << " " << G << " " << delta << " 1e300 0\n";
  in << "neighbor 0.0005 bin\nrun 0\ninclude displace.in\n"
     << "dump 1 all custom 1 forces.dump id fx fy fz\ndump_modify 1 format float %.17g sort id\nrun 0\n";
  dir.write("in.test", in.str());
  const auto r = cg::testing::run("cd '" + dir.path().string() + "' && lmp -in in.test -log none -screen none");
  EXPECT_EQ(r.status, 0) << r.err << r.out;
  sim.compute_forces_only();
  std::ifstream df(dir / "forces.dump");
  std::string line;
  for (int k = 0; k < 9; ++k) std::getline(df, line);
  std::map<std::int64_t, std::array<double, 3>> lmp;
  std::int64_t id;
  double fx, fy, fz;
  while (df >> id >> fx >> fy >> fz) lmp[id] = {fx, fy, fz};
  EXPECT_EQ(lmp.size(), sim.size());
  double fmax = 0, err = 0;
  for (std::size_t i = 0; i < sim.size() && lmp.size() == sim.size(); ++i) {
    const auto& L = lmp.at(sim.body().id[i]);
    for (int d = 0; d < 3; ++d) {
      fmax = std::max(fmax, std::abs(L[d]));
      err = std::max(err, std::abs(sim.force_density()[3 * i + d] - L[d]));
    }
  }
  return {err, fmax};
}

// Forces equal LAMMPS' (lmp subprocess, same data file, displaced configuration, dump of f) to
// 1e-10 of the largest force: both evaluate the same expressions in double precision; only the
// summation order differs (round-off ~1e-15 of the largest terms). The displacements (6% of the
// spacing) press some bonded neighbours below 0.9 r0: the bond loop's contact is in.
class pdLammpsForces : public ::testing::TestWithParam<std::string> {};

TEST_P(pdLammpsForces, Agree) {
  const std::string name = GetParam();
  auto sim = simulate(block(9, 8, 7, a, rho, false), model(name), opts());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.06 * a, 0.06 * a);
  for (std::size_t i = 0; i < sim->size(); ++i)
    for (int d = 0; d < 3; ++d) sim->x()[3 * i + d] = sim->body().x[3 * i + d] + u(rng);
  const auto [err, fmax] = lammps_force_error(*sim, name);
  EXPECT_GT(fmax, 0.01 * force_scale());
  EXPECT_GT(sim->contact_pairs(), 0u);
  EXPECT_LE(err, 1e-10 * fmax) << name << ": max |f - f_lammps| = " << err << ", max |f| = " << fmax;
}

// Contact between pairs that share no bond (from the contact list, not the bond loop): two
// blocks 4 spacings apart (beyond the horizon of 3: no bonds between them), the upper one then
// moved down by 3.2 spacings (facing layers 0.8 spacing apart, under 1.35 lc) with a 6% jitter.
// Same tolerance as above. The pressed faces carry forces of order 15 c V 0.55 lc / delta
// (0.55 lc overlap), far above the round-off; the interior of the blocks (rigid shifts) feels
// only the jitter.
TEST_P(pdLammpsForces, UnbondedContact) {
  const std::string name = GetParam();
  Body b = block(6, 6, 8, a, rho, false);
  const double gap = 3 * a;
  std::vector<char> upper(b.nodes(), 0);
  for (std::size_t i = 0; i < b.nodes(); ++i)
    if (b.x[3 * i + 2] > 4 * a) {
      b.x[3 * i + 2] += gap;
      upper[i] = 1;
    }
  b.box.len[2] += gap;
  // Upper-block membership by id (simulate() reorders the nodes).
  std::map<std::int64_t, char> up;
  for (std::size_t i = 0; i < b.nodes(); ++i) up[b.id[i]] = upper[i];
  auto sim = simulate(std::move(b), model(name), opts());
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-0.06 * a, 0.06 * a);
  for (std::size_t i = 0; i < sim->size(); ++i)
    for (int d = 0; d < 3; ++d)
      sim->x()[3 * i + d] =
          sim->body().x[3 * i + d] + u(rng) - (d == 2 && up.at(sim->body().id[i]) ? gap + 0.2 * a : 0.0);
  const auto [err, fmax] = lammps_force_error(*sim, name);
  EXPECT_GT(sim->contacts().pairs(), 0u);  // the unbonded pairs are in the list
  EXPECT_GT(fmax, 1.0 * force_scale());
  EXPECT_LE(err, 1e-10 * fmax) << name << ": max |f - f_lammps| = " << err << ", max |f| = " << fmax;
}

INSTANTIATE_TEST_SUITE_P(pdModels, pdLammpsForces, ::testing::Values("pmb", "lps"));

// The contact list searches only from nodes that moved far enough to touch an unbonded one
// (contact.hpp). Two blocks 4 spacings apart collide at 2 x 60 m/s: the run must be bitwise the
// same as with every node searched at every build (a simulation given its bonds explicitly does
// not assume they are all the pairs within the horizon), and the collision must really happen
// through the list (unbonded pairs in contact).
TEST(pdContact, MovedNodeSearchEqualsFullSearch) {
  Body b = block(5, 5, 8, a, rho, false);
  for (std::size_t i = 0; i < b.nodes(); ++i) {
    const bool up = b.x[3 * i + 2] > 4 * a;
    if (up) b.x[3 * i + 2] += 3 * a;
    b.velocity[3 * i + 2] = up ? -60.0 : 60.0;
  }
  b.box.len[2] += 3 * a;
  sort_morton(b);
  Options o = opts();
  Failure f;
  f.s00 = 0.01;
  Simulation moved(b, make_pmb(cPMB, delta, f), o);
  Simulation full(b, make_pmb(cPMB, delta, f), o, build_bonds(b, delta));
  std::size_t listed = 0, touching = 0;
  for (int s = 0; s < 40; ++s) {
    moved.run(10);
    full.run(10);
    listed = std::max(listed, moved.contacts().pairs());
    touching = std::max(touching, moved.contact_pairs());
  }
  EXPECT_GT(listed, 0u);
  EXPECT_GT(touching, 0u);
  EXPECT_GT(full.contacts().builds(), 1u);
  EXPECT_EQ(moved.x(), full.x());
  EXPECT_EQ(moved.v(), full.v());
  EXPECT_EQ(moved.bonds().broken_flags(), full.bonds().broken_flags());
}

// Bonds are stored once (row of the lower node, partners ascending); read back as directed rows
// they are exactly the brute-force set of pairs within the horizon (minimum image on periodic
// axes), with r0 bitwise the brute-force distance.
// Cases: the cell search with cells of delta/2 (K = 2) on one thread, periodic or not; the
// threaded search (>= 2048 nodes); and a sparse body (one node far away: the cells of delta/2
// would outnumber the nodes, so cells of delta, K = 1).
TEST(pdStorage, BondsStoredOnceEqualBruteForce) {
  for (int c = 0; c < 4; ++c) {
    const bool periodic = c == 1;
    Body b = c == 2 ? block(16, 13, 12, a, rho, false) : block(9, 8, 7, a, rho, periodic);
    if (c == 3) b.x[3 * (b.nodes() - 1)] += 2000 * a;
    sort_morton(b);
    const Bonds bo = build_bonds(b, delta);
    const Periodicity per = periodicity(b.box);
    const std::size_t n = b.nodes();
    ASSERT_EQ(bo.nodes(), n);
    for (std::size_t i = 0; i < n; ++i)
      for (auto k = bo.offsets[i]; k < bo.offsets[i + 1]; ++k) {
        ASSERT_GT(bo.partner[static_cast<std::size_t>(k)], static_cast<std::int32_t>(i));
        if (k > bo.offsets[i]) {
          ASSERT_GT(bo.partner[static_cast<std::size_t>(k)], bo.partner[static_cast<std::size_t>(k - 1)]);
        }
      }
    const DirectedRows d = directed_rows(bo);
    std::size_t brute = 0;
    for (std::size_t i = 0; i < n; ++i) {
      std::vector<std::pair<std::int32_t, double>> want;
      for (std::size_t j = 0; j < n; ++j) {
        if (j == i) continue;
        double dx = b.x[3 * i] - b.x[3 * j], dy = b.x[3 * i + 1] - b.x[3 * j + 1], dz = b.x[3 * i + 2] - b.x[3 * j + 2];
        if (per.any) per.apply(dx, dy, dz);
        const double rsq = dx * dx + dy * dy + dz * dz;
        if (rsq <= delta * delta) want.emplace_back(static_cast<std::int32_t>(j), std::sqrt(rsq));
      }
      brute += want.size();
      ASSERT_EQ(static_cast<std::size_t>(d.offsets[i + 1] - d.offsets[i]), want.size()) << "node " << i;
      for (std::size_t q = 0; q < want.size(); ++q) {
        const auto e = static_cast<std::size_t>(d.offsets[i]) + q;
        EXPECT_EQ(d.partner[e], want[q].first);
        EXPECT_EQ(bo.length(static_cast<std::size_t>(d.bond[e])), want[q].second);
      }
    }
    EXPECT_EQ(bo.directed(), brute);
    EXPECT_EQ(2 * bo.size(), brute);
  }
}

// A body's directed CSR bonds become bonds stored once: an entry i -> j pairs with the entry
// j -> i of the opposite vector (origin keeps both); a pair with two periodic images is two bonds,
// shortest first.
TEST(pdStorage, BodyBondsToStoredOnce) {
  Body b = block(3, 1, 1, a, rho, true);
  // directed rows: 0 -> {1, 2}, 1 -> {0, 2 (+a), 2 (-2a)}, 2 -> {0, 1 (-a), 1 (+2a)}
  set_bonds(b, {0, 2, 5, 8}, {1, 2, 0, 2, 2, 0, 1, 1},
            {a, 0, 0, 2 * a, 0, 0, -a, 0, 0, a, 0, 0, -2 * a, 0, 0, -2 * a, 0, 0, -a, 0, 0, 2 * a, 0, 0});
  const Bonds bo = bonds_from_body(b);
  ASSERT_EQ(bo.size(), 4u);
  EXPECT_EQ(bo.partner, (std::vector<std::int32_t>{1, 2, 2, 2}));
  EXPECT_EQ(bo.offsets, (std::vector<std::int64_t>{0, 2, 4, 4}));
  // [2b] the lower node's own entry, [2b+1] the partner's.
  EXPECT_EQ(bo.origin, (std::vector<std::int64_t>{0, 2, 1, 5, 3, 6, 4, 7}));
  EXPECT_DOUBLE_EQ(bo.length(0), a);
  EXPECT_DOUBLE_EQ(bo.length(1), 2 * a);
  EXPECT_DOUBLE_EQ(bo.length(2), a);
  EXPECT_DOUBLE_EQ(bo.length(3), 2 * a);
  EXPECT_EQ(bo.broken_count(), 0u);
  const DirectedRows d = directed_rows(bo);
  EXPECT_EQ(d.offsets, b.offsets);
  EXPECT_EQ(d.partner, b.partner);
  // An entry without a mirror is a bond of its own (the body's lists need not be symmetric):
  // 2 -> 1 at -1.5a (vector 1 -> 2 of +1.5a) mirrors neither 1 -> 2 entry.
  Body odd = b;
  odd.zeta[3 * 7] = 1.5 * a;
  const Bonds bd = bonds_from_body(odd);
  EXPECT_EQ(bd.partner, (std::vector<std::int32_t>{1, 2, 2, 2, 2}));
  EXPECT_EQ(bd.origin, (std::vector<std::int64_t>{0, 2, 1, 5, 3, 6, -1, 7, 4, -1}));
  EXPECT_DOUBLE_EQ(bd.length(3), 1.5 * a);
  set_bonds(b, {0, 1, 1, 1}, {1}, {a, 0, 0});  // 0 -> 1 only
  EXPECT_EQ(bonds_from_body(b).origin, (std::vector<std::int64_t>{0, -1}));
  // A node's bond to its own image carries no force at a fixed box: skipped, counted.
  set_bonds(b, {0, 2, 2, 2}, {0, 0}, {3 * a, 0, 0, -3 * a, 0, 0});
  std::size_t self = 0;
  EXPECT_EQ(bonds_from_body(b, &self).size(), 0u);
  EXPECT_EQ(self, 2u);
}

// A lattice with integer coordinates has 8 distinct bond lengths at horizon 3.0001 (sqrt(n),
// n = 1 .. 9 but 7), so its bonds are coded (1 byte per bond): every length is the exact brute-force
// |x_j - x_i|, and the broken flags live in the codes (set, counted, written, read, kept by
// decoding). A perturbed block has a length per bond: it keeps r0.
// The block has more than kOmpMinNodes nodes: its rows are coded in one chunk per thread.
TEST(pdStorage, LatticeLengthsCodedOthersStored) {
  Body b = block(14, 13, 12, 1.0, rho, false);
  sort_morton(b);
  Bonds bo = build_bonds(b, 3.0001);
  ASSERT_TRUE(bo.coded());
  EXPECT_TRUE(bo.r0.empty());
  ASSERT_EQ(bo.code.size(), bo.size());
  const std::vector<double> want = {
      1, std::sqrt(2.0), std::sqrt(3.0), 2, std::sqrt(5.0), std::sqrt(6.0), std::sqrt(8.0), 3};
  EXPECT_EQ(bo.lengths, want);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(bo.offsets[i]); k < static_cast<std::size_t>(bo.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(bo.partner[k]);
      const double dx = b.x[3 * j] - b.x[3 * i], dy = b.x[3 * j + 1] - b.x[3 * i + 1],
                   dz = b.x[3 * j + 2] - b.x[3 * i + 2];
      ASSERT_EQ(bo.length(k), std::sqrt(dx * dx + dy * dy + dz * dz)) << "bond " << k;
      ++checked;
    }
  EXPECT_EQ(checked, bo.size());
  // Broken flags in the codes.
  EXPECT_EQ(bo.broken_count(), 0u);
  const std::size_t k1 = 5, k2 = bo.size() - 1;
  const double len1 = bo.length(k1);
  bo.set_broken(k1);
  bo.set_broken(k2);
  EXPECT_TRUE(bo.is_broken(k1));
  EXPECT_FALSE(bo.is_broken(k1 + 1));
  EXPECT_EQ(bo.length(k1), len1);
  EXPECT_EQ(bo.broken_count(), 2u);
  std::vector<std::uint8_t> flags = bo.broken_flags();
  EXPECT_EQ(flags[k1] + flags[k2], 2);
  flags[k2] = 0;
  flags[0] = 1;
  bo.set_broken_flags(flags);
  EXPECT_TRUE(bo.is_broken(0) && bo.is_broken(k1) && !bo.is_broken(k2));
  EXPECT_EQ(bo.broken_count(), 2u);
  // Decoding keeps every length and flag, as r0.
  const Bonds coded = bo;
  bo.decode_lengths();
  EXPECT_FALSE(bo.coded());
  ASSERT_EQ(bo.r0.size(), bo.size());
  for (std::size_t k = 0; k < bo.size(); ++k) {
    ASSERT_EQ(bo.length(k), coded.length(k));
    ASSERT_EQ(bo.is_broken(k), coded.is_broken(k));
  }
  EXPECT_EQ(bo.broken_count(), 2u);
  EXPECT_LT(coded.bytes(), bo.bytes() - 6 * bo.size());  // 7 bytes less per bond
  // A perturbed block: r0.
  Body p = block(9, 8, 7, 1.0, rho, false);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.01, 0.01);
  for (auto& x : p.x) x += u(rng);
  sort_morton(p);
  const Bonds bp = build_bonds(p, 3.0001);
  EXPECT_FALSE(bp.coded());
  EXPECT_TRUE(bp.code.empty());
  ASSERT_EQ(bp.r0.size(), bp.size());
  for (std::size_t k = 0; k < bp.size(); ++k) ASSERT_GT(bp.r0[k], 0.0);
}

// Per-node sums over the bonds (damage, the node stiffness of the stable time step) are summed in
// parallel in the serial loop's order (libcg/src/pd/node_sums.hpp): on 1, 2 and 3 threads bitwise
// equal to the serial loop written out here, on a periodic block (bonds across the faces reach
// the first thread's nodes from the last rows' far partners) larger than kOmpMinNodes with a
// seventh of its bonds broken.
TEST(pdStorage, NodeSumsAreTheSerialSumsOnEveryThreadCount) {
  Body b = block(14, 13, 12, a, rho, true);
  sort_morton(b);
  Bonds bo = build_bonds(b, delta);
  ASSERT_GE(b.nodes(), kOmpMinNodes);
  for (std::size_t k = 0; k < bo.size(); k += 7) bo.set_broken(k);
  const std::size_t n = b.nodes();
  std::vector<double> all(n, 0.0), alive(n, 0.0), stiff(n, 0.0);
  const double half_lc = 0.5 * a;
  for (std::size_t i = 0; i < n; ++i)
    for (auto k = static_cast<std::size_t>(bo.offsets[i]); k < static_cast<std::size_t>(bo.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(bo.partner[k]);
      const double keep = bo.is_broken(k) ? 0.0 : 1.0;
      all[i] += b.volume[j];
      all[j] += b.volume[i];
      alive[i] += keep * b.volume[j];
      alive[j] += keep * b.volume[i];
      const double r0 = bo.length(k), beta = partial_volume_scale(r0, delta, half_lc);
      stiff[i] += cPMB / r0 * b.volume[j] * beta;
      stiff[j] += cPMB / r0 * b.volume[i] * beta;
    }
  std::vector<double> want(n);
  for (std::size_t i = 0; i < n; ++i) want[i] = 1.0 - alive[i] / all[i];
  const auto model = make_pmb(cPMB, delta, Failure{});
  ForceInput in;
  in.n = n;
  in.vol = b.volume.data();
  in.half_lc = half_lc;
  for (int T : {1, 2, 3}) {
    omp_set_num_threads(T);
    EXPECT_EQ(damage(bo, b), want) << T << " threads";
    std::vector<double> k;
    model->node_stiffness(bo, in, k);
    EXPECT_EQ(k, stiff) << T << " threads";
  }
  omp_set_num_threads(2);
}

// Forces with the bonds stored once and the thread windows of kernels.hpp: bitwise the same on a
// repeat with the same thread count; equal across 1, 2 and 3 threads to 1e-12 of the largest
// force (same terms, different summation order: round-off only); the same bonds break in a step.
// The block has more than kOmpMinNodes nodes so the loops really run threaded.
TEST(pdStorage, ThreadCountIndependentAndDeterministic) {
  for (const std::string name : {"pmb", "lps"}) {
    Failure f;
    f.s00 = 0.004;
    f.alpha = 0.25;
    std::map<int, std::vector<double>> force;
    std::map<int, std::vector<std::uint8_t>> broken;
    std::vector<double> again;
    for (int T : {1, 2, 3, 2}) {
      omp_set_num_threads(T);
      auto s = simulate(block(14, 13, 12, a, rho, false),
                        name == "pmb" ? make_pmb(cPMB, delta, f) : make_lps(K, G, delta, f), opts());
      ASSERT_GE(s->size(), kOmpMinNodes);
      std::mt19937_64 rng(11);
      std::uniform_real_distribution<double> u(-0.01 * a, 0.01 * a);
      for (std::size_t i = 0; i < s->size(); ++i)
        for (int c = 0; c < 3; ++c) s->x()[3 * i + c] = s->body().x[3 * i + c] + u(rng);
      s->compute_forces_only();
      if (force.count(T)) {
        again = s->force_density();
      } else {
        force[T] = s->force_density();
      }
      s->setup();
      s->step();
      broken[T] = s->bonds().broken_flags();
    }
    omp_set_num_threads(2);
    EXPECT_EQ(again, force[2]) << name << ": not bitwise reproducible on 2 threads";
    const double fmax = max_abs(force[1]);
    ASSERT_GT(fmax, 0.0);
    for (int T : {2, 3}) {
      double err = 0;
      for (std::size_t k = 0; k < force[1].size(); ++k) err = std::max(err, std::abs(force[T][k] - force[1][k]));
      EXPECT_LT(err, 1e-12 * fmax) << name << " on " << T << " threads";
      EXPECT_EQ(broken[T], broken[1]) << name << " on " << T << " threads";
    }
    std::size_t nb = 0;
    for (auto x : broken[1]) nb += x;
    EXPECT_GT(nb, 0u) << name;
  }
}
