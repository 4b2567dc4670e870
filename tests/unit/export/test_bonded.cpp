// The bonded network of a body run by `mpirun -np 2 lmp` against cg-pd (model pmb_bond, the
// engine the network stands for) on the same body: forces and trajectories.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "cg/core/error.hpp"
#include "cg/export/bonded.hpp"
#include "cg/export/micromodulus.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/pd/model.hpp"
#include "cg/pd/simulation.hpp"
#include "export_util.hpp"
#include "support/testing.hpp"

namespace ex = cg::exporter;
namespace et = cg::exporter::test;
namespace t = cg::testing;

namespace {

double longest_bond(const cg::body::Body& b) {
  double l = 0;
  for (std::size_t k = 0; k < b.nbonds(); ++k)
    l = std::max(l, Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm());
  return l;
}

// Writes the network, runs it on two ranks, returns the dump frames (id xu yu zu vx vy vz fx fy fz).
std::map<long, std::vector<std::vector<double>>> run_lammps_network(const cg::body::Body& b, const ex::BondedOptions& o,
                                                                    const t::TempDir& dir,
                                                                    ex::BondedNetwork* net = nullptr) {
  const ex::BondedNetwork n = ex::bonded_network(b, o);
  if (net) *net = n;
  {
    std::ofstream d(dir / "bonds.data");
    ex::write_bonded_data(d, b, n, "# test\n");
    std::ofstream i(dir / "in.bonds");
    ex::write_bonded_input(i, b, n, o, "bonds.data", "# test\n");
  }
  const auto r = t::run(et::mpirun_lmp(dir.path(), 2, "in.bonds"));
  EXPECT_EQ(r.status, 0) << "stderr: " << r.err << "stdout: " << r.out << t::read_text(dir / "log.lammps");
  return et::read_dump((dir / "dump.bonds").string());
}

struct Deviation {
  double x = 0, v = 0, f = 0;  // max difference relative to the largest displacement, velocity, force
};

// LAMMPS frame (sorted by id = node index + 1) against cg-pd's state (nodes in body order).
Deviation deviation(const std::vector<std::vector<double>>& rows, const cg::pd::Simulation& sim) {
  const auto& b = sim.body();
  double du = 0, umax = 0, dv = 0, vmax = 0, df = 0, fmax = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      const double F = sim.force_density()[3 * i + c] * b.volume[i];
      umax = std::max(umax, std::abs(sim.x()[3 * i + c] - b.x[3 * i + c]));
      du = std::max(du, std::abs(rows[i][1 + c] - sim.x()[3 * i + c]));
      vmax = std::max(vmax, std::abs(sim.v()[3 * i + c]));
      dv = std::max(dv, std::abs(rows[i][4 + c] - sim.v()[3 * i + c]));
      fmax = std::max(fmax, std::abs(F));
      df = std::max(df, std::abs(rows[i][7 + c] - F));
    }
  return {du / umax, dv / vmax, df / fmax};
}

// cg-pd's forces (V_i f_i) at LAMMPS' positions of a frame, against LAMMPS' forces there.
double force_check(const std::vector<std::vector<double>>& rows, cg::pd::Simulation& sim) {
  for (std::size_t i = 0; i < sim.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c) sim.x()[3 * i + c] = rows[i][1 + c];
  sim.compute_forces_only();
  double df = 0, fmax = 0;
  for (std::size_t i = 0; i < sim.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      const double F = sim.force_density()[3 * i + c] * sim.body().volume[i];
      fmax = std::max(fmax, std::abs(F));
      df = std::max(df, std::abs(rows[i][7 + c] - F));
    }
  return df / fmax;
}

void random_velocities(cg::body::Body& b, double sd, unsigned seed) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> n(0.0, sd);
  b.velocity.resize(3 * b.nodes());
  for (auto& v : b.velocity) v = n(g);
}

// Runs both codes for `steps` and checks every dump frame; returns the last frame's deviation.
Deviation compare_runs(const cg::body::Body& b, std::int64_t steps, const t::TempDir& dir, double* strict = nullptr) {
  ex::BondedOptions o;
  o.steps = steps;
  o.dump_every = steps / 4;
  ex::BondedNetwork net;
  const auto frames = run_lammps_network(b, o, dir, &net);
  EXPECT_EQ(frames.size(), 5u);
  cg::pd::Options po;
  po.dt = 0.5 * net.stable_dt;
  po.contact = false;
  cg::pd::Simulation sim(b, cg::pd::make_pmb_per_bond(longest_bond(b), cg::pd::Failure{}, b), po);
  sim.setup();
  Deviation last;
  for (const auto& [step, rows] : frames) {
    EXPECT_EQ(rows.size(), b.nodes());
    if (rows.size() != b.nodes()) return last;
    sim.run(step - sim.step_count());
    if (step == 0) continue;  // the reference state: no forces
    last = deviation(rows, sim);
    std::printf("step %ld: x %.3g v %.3g f %.3g\n", step, last.x, last.v, last.f);
  }
  if (strict && !frames.empty()) *strict = force_check(frames.rbegin()->second, sim);
  return last;
}

}  // namespace

// Periodic LJ crystal body (T = 0, atoms displaced by up to 0.05 sigma: every bond its own rest
// length and stiffness, 9984 bonds of ~as many types), random velocities (sd 0.05). LAMMPS on 2
// ranks and cg-pd agree at every dump over 200 steps (displacements ~3e-2 sigma): measured x, v
// and f deviations ~1e-13 growing to ~1e-12; cg-pd's forces at LAMMPS' positions 1e-14. The test
// asks 1e-10 for all.
TEST(exportBonded, PeriodicCrystalMatchesCgPdOnTwoRanks) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.05), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  random_velocities(body, 0.05, 7);
  t::TempDir dir;
  double strict = 1;
  const Deviation d = compare_runs(body, 200, dir, &strict);
  std::printf("strict force check %.3g\n", strict);
  EXPECT_LT(d.x, 1e-10);
  EXPECT_LT(d.v, 1e-10);
  EXPECT_LT(d.f, 1e-10);
  EXPECT_LT(strict, 1e-10);
}

// A free (non-periodic) LJ crystal body made nonuniform: node volumes and masses scaled by
// random factors in [0.8, 1.2], every directed entry's C by one in [0.5, 1.5] (so a bond's two
// entries differ and the network takes their mean, as cg-pd), and one bond entry removed (its
// bond keeps half the stiffness). Shrink-wrapped LAMMPS box on 2 ranks against cg-pd: measured
// ~1e-13 to 1e-12 as the periodic case; the test asks 1e-10.
TEST(exportBonded, NonuniformFreeBodyMatchesCgPdOnTwoRanks) {
  const auto ref = t::run_lammps(et::plus(et::fcc(3, 0.03, 1, false), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  ASSERT_FALSE(body.box.periodic[0]);
  std::mt19937_64 g(11);
  std::uniform_real_distribution<double> u(0.8, 1.2), w(0.5, 1.5);
  for (std::size_t i = 0; i < body.nodes(); ++i) {
    const double s = u(g);
    body.volume[i] *= s;
    body.mass[i] *= s * u(g);
  }
  for (std::size_t k = 0; k < body.nbonds(); ++k) {
    const double s = w(g);
    for (std::size_t q = 0; q < 9; ++q) body.C[9 * k + q] *= s;
  }
  // Drop the first entry of node 0 (CSR: shift the rest).
  {
    const std::size_t k = 0;
    body.partner.erase(body.partner.begin() + static_cast<std::ptrdiff_t>(k));
    body.zeta.erase(body.zeta.begin(), body.zeta.begin() + 3);
    body.f0.erase(body.f0.begin(), body.f0.begin() + 3);
    body.C.erase(body.C.begin(), body.C.begin() + 9);
    body.family_of_bond.erase(body.family_of_bond.begin());
    for (std::size_t i = 1; i < body.offsets.size(); ++i) body.offsets[i] -= 1;
  }
  random_velocities(body, 0.05, 3);
  t::TempDir dir;
  ex::BondedNetwork net = ex::bonded_network(body);
  EXPECT_EQ(net.unmirrored, 1u);
  EXPECT_GT(net.mass.size(), body.nodes() / 2);  // masses all differ
  double strict = 1;
  const Deviation d = compare_runs(body, 200, dir, &strict);
  EXPECT_LT(d.x, 1e-10);
  EXPECT_LT(d.v, 1e-10);
  EXPECT_LT(d.f, 1e-10);
  EXPECT_LT(strict, 1e-10);
}

// Type merging: a perfect crystal's equivalent bonds (rest lengths equal to round-off, K to
// ~1e-14) share a type; K and r0 of every bond change by at most the tolerances.
TEST(exportBonded, BondTypesMergeWithinTheTolerance) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0), et::kLjPair));
  const auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  const auto n = ex::bonded_network(body);
  EXPECT_EQ(n.K.size(), 5u);  // the fcc shells within 2.5 sigma: 1.096, 1.550, 1.898, 2.191, 2.450
  EXPECT_LE(n.type_change, 1e-12);
  EXPECT_LE(n.length_change, 1e-14 * 6.2 / 1.09);  // within 1e-14 of the largest coordinate
  EXPECT_EQ(n.mass.size(), 1u);
  for (std::size_t q = 0; q < n.bi.size(); ++q) {
    const auto t = static_cast<std::size_t>(n.btype[q] - 1);
    const Eigen::Vector3d d = body.box.minimum_image(
        Eigen::Vector3d(body.x[3 * n.bj[q]] - body.x[3 * n.bi[q]], body.x[3 * n.bj[q] + 1] - body.x[3 * n.bi[q] + 1],
                        body.x[3 * n.bj[q] + 2] - body.x[3 * n.bi[q] + 2]));
    EXPECT_NEAR(n.r0[t], d.norm(), 1e-13);
  }
  // K = V^2 c / (2 r0) with c = r phi''(r) / V^2 for a T = 0 pair body: K = phi''(r0) / 2.
  for (std::size_t t = 0; t < n.K.size(); ++t) {
    const double r = n.r0[t], sr6 = std::pow(1 / r, 6);
    const double phi2 = 4 * (156 * sr6 * sr6 - 42 * sr6) / (r * r);
    EXPECT_NEAR(n.K[t], phi2 / 2, 1e-12 * std::abs(phi2)) << "r0 " << r;
  }
}

// Bonds longer than 0.45 of a periodic box cannot be LAMMPS bonds (closest images): refused
// with the bond and the box named. A 3 x 3 x 3-cell crystal (box 4.65) has bonds to 2.45.
TEST(exportBonded, RefusesBondsAcrossHalfTheBox) {
  const auto ref = t::run_lammps(et::plus(et::fcc(3, 0.0), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  body.source = "small.h5";
  try {
    ex::bonded_network(body);
    ADD_FAILURE();
  } catch (const cg::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("small.h5: bonded network: bond "), std::string::npos) << m;
    EXPECT_NE(m.find("more than 0.45 of the periodic box"), std::string::npos) << m;
  }
}

// A 1D body: a harmonic chain homogenized onto a grid of spacing 0.32 h (each family bond split
// onto three grid vectors with quadratic Lagrange weights, one of them negative: stiffnesses of
// both signs). LAMMPS runs it in 3D with y, z fixed ('f' boundaries, zero
// velocities: the chain's bond forces have no y, z component); cg-pd moves it along x. Measured
// ~1e-13; the test asks 1e-10.
TEST(exportBonded, HomogenizedChainMatchesCgPdOnTwoRanks) {
  const double h = 1.0, M = 1.0, mu = 1.0;
  cg::body::AtomSet s;
  s.units = "lj";
  s.dimension = 1;
  s.box.len = {32 * h, 1, 1};
  for (int k = 0; k < 32; ++k) {
    s.mean.insert(s.mean.end(), {k * h, 0.5, 0.5});
    s.mass.push_back(M);
    s.species.push_back(1);
  }
  s.covariance.assign(9 * 32, 0.0);
  s.potential = "style='harmonic'\nspring=" + std::to_string(mu) + "\nr0=" + std::to_string(h) + "\n";
  cg::homogenize::Weighting phi("gaussian", {1.2 * h, 1, 1}, 1);
  cg::homogenize::HomogenizeOptions opt;
  opt.spacing = {0.32 * h, 0, 0};
  auto body = cg::homogenize::homogenize_body(cg::body::build_body(s), phi, opt);
  double cmin = INFINITY;
  for (std::size_t k = 0; k < body.nbonds(); ++k) cmin = std::min(cmin, ex::central_micromodulus(body, k));
  std::printf("chain: %zu nodes, %zu bond entries, smallest c %.3g\n", body.nodes(), body.nbonds(), cmin);
  EXPECT_LT(cmin, 0.0);
  random_velocities(body, 0.05, 5);
  for (std::size_t i = 0; i < body.nodes(); ++i) body.velocity[3 * i + 1] = body.velocity[3 * i + 2] = 0;
  t::TempDir dir;
  double strict = 1;
  const Deviation d = compare_runs(body, 200, dir, &strict);
  EXPECT_LT(d.x, 1e-10);
  EXPECT_LT(d.v, 1e-10);
  EXPECT_LT(d.f, 1e-10);
  EXPECT_LT(strict, 1e-10);
}

// What a non-central body loses: the homogenized fcc LJ body (grid h = a, full tensor bonds)
// exported as a network; the network's own elastic tensor, c_ijkl = (1/V) sum_bonds 2 K r0^2
// e_i e_j e_k e_l (from the written K, r0 and the node positions), is central_projection's
// `central` (1e-12), and differs from the body's (`full`): C11 105.50 against 97.72, C12 51.74
// against 55.63; the atomistic body's 98.67, 55.16 (the numbers docs/tools/cg-pd.md reports for
// pmb_bond, from numpy sums over the files).
TEST(exportBonded, CentralProjectionOfAGridBody) {
  const auto ref = t::run_lammps(et::plus(et::fcc(8, 0.0), et::kLjPair));
  const auto atoms = cg::body::build_body(et::atoms_of(ref, et::kLj));
  cg::homogenize::Weighting phi("cubic_spline", {et::kA / 2, et::kA / 2, et::kA / 2}, 3);
  cg::homogenize::HomogenizeOptions opt;
  opt.spacing = {et::kA, et::kA, et::kA};
  const auto grid = cg::homogenize::homogenize_body(atoms, phi, opt);
  const auto net = ex::bonded_network(grid);
  const auto cp = ex::central_projection(grid);
  Eigen::Matrix<double, 9, 9> c = Eigen::Matrix<double, 9, 9>::Zero();
  for (std::size_t q = 0; q < net.bi.size(); ++q) {
    const auto t = static_cast<std::size_t>(net.btype[q] - 1);
    Eigen::Vector3d d(grid.x[3 * net.bj[q]] - grid.x[3 * net.bi[q]],
                      grid.x[3 * net.bj[q] + 1] - grid.x[3 * net.bi[q] + 1],
                      grid.x[3 * net.bj[q] + 2] - grid.x[3 * net.bi[q] + 2]);
    d = grid.box.minimum_image(d);
    Eigen::Matrix<double, 9, 1> p;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) p(3 * i + j) = d[i] * d[j] / d.squaredNorm();
    c += 2 * net.K[t] * net.r0[t] * net.r0[t] * p * p.transpose();
  }
  c /= grid.total_volume();
  EXPECT_LT((c - cp.central).norm(), 1e-12 * cp.central.norm());
  std::printf("%s", cp.text().c_str());
  EXPECT_NEAR(cp.full(0, 0), 97.72, 0.01);
  EXPECT_NEAR(cp.central(0, 0), 105.50, 0.01);
  EXPECT_NEAR(cp.central(0, 4), 51.74, 0.01);
  const auto ca = ex::central_projection(atoms);  // the atomistic body: 98.67 55.16
  EXPECT_NEAR(ca.central(0, 0), 98.67, 0.01);
  EXPECT_NEAR(ca.central(0, 4), 55.16, 0.01);
  EXPECT_LT(ca.max_residual_force, 1e-10);  // a perfect periodic crystal: f0 balanced
}

// Units travel: the same crystal labelled metal (eV, Angstrom, ps, g/mol: ftm2v = 1/1.0364e-4)
// runs in LAMMPS with the deck's default time step (half the stable estimate, in ps) and agrees
// with cg-pd as in lj units.
TEST(exportBonded, MetalUnitsMatchCgPd) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.05), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  body.units = "metal";
  random_velocities(body, 0.5, 9);  // A/ps
  t::TempDir dir;
  const Deviation d = compare_runs(body, 100, dir);
  EXPECT_LT(d.x, 1e-10);
  EXPECT_LT(d.v, 1e-10);
  EXPECT_LT(d.f, 1e-10);
  EXPECT_NE(t::read_text(dir / "in.bonds").find("units metal"), std::string::npos);
}
