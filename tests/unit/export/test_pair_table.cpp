// LAMMPS pair_style table files from a body's bond micropotentials, checked by LAMMPS itself:
// the exported tables loaded in the embedded LAMMPS give the energies and forces of the original
// pair potential (T = 0) and of the body (cg::body::nodal_energy_forces); the thermal table of a
// Morse body against the closed-form Gaussian average of the Morse potential.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "cg/core/error.hpp"
#include "cg/export/pair_table.hpp"
#include "export_util.hpp"
#include "support/testing.hpp"

namespace ex = cg::exporter;
namespace et = cg::exporter::test;
namespace t = cg::testing;

namespace {

struct Compare {
  double energy = 0;  // |dE| / |E|
  double force = 0;   // max |dF| / max |F|
};

Compare compare(double e1, const std::vector<double>& f1, double e2, const std::vector<double>& f2) {
  Compare c;
  c.energy = std::abs(e1 - e2) / std::abs(e2);
  double fm = 0, df = 0;
  for (std::size_t k = 0; k < f1.size(); ++k) {
    fm = std::max(fm, std::abs(f2[k]));
    df = std::max(df, std::abs(f1[k] - f2[k]));
  }
  c.force = df / fm;
  return c;
}

// Writes the tables into dir and returns LAMMPS' pe and forces for `setup` with them.
t::LammpsRef with_tables(const ex::PairTables& tab, const t::TempDir& dir, const std::vector<std::string>& setup) {
  {
    std::ofstream f(dir / "pair.table");
    ex::write_pair_tables(f, tab, "# test\n");
  }
  std::vector<std::string> cmds = setup;
  std::istringstream lines(tab.commands((dir / "pair.table").string()));
  for (std::string l; std::getline(lines, l);) cmds.push_back(l);
  return t::run_lammps(cmds);
}

// Body forces nodal_energy_forces in LAMMPS' id order (the body keeps LAMMPS' atom order).
Compare against_body(const cg::body::Body& b, const t::LammpsRef& lmp) {
  const auto ev = cg::body::nodal_energy_forces(b, b.x);
  return compare(lmp.pe, lmp.f, ev.energy, ev.force);
}

}  // namespace

// T = 0 LJ crystal, atoms displaced by up to 0.05 sigma: the tables (spline in r^2, N = 20000)
// reproduce lj/cut's energy and forces. Measured: energy 1.9e-14, forces 1.2e-12 (relative to
// the largest force); the tolerances are 20x that. The linear style (second order in the r^2
// spacing) is measured too: energy 1.5e-7, forces 7.9e-7 at N = 20000 (tolerances 10x).
TEST(exportPairTable, LammpsTableReproducesLjAndTheBody) {
  const auto setup = et::fcc(4, 0.05);
  const auto ref = t::run_lammps(et::plus(setup, et::kLjPair));
  const auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  t::TempDir dir;
  const auto tab = ex::pair_tables(body);
  ASSERT_EQ(tab.tables.size(), 1u);
  EXPECT_EQ(tab.tables[0].entries, body.nbonds());
  EXPECT_DOUBLE_EQ(tab.cutoff, 2.5);
  const auto lmp = with_tables(tab, dir, setup);
  const Compare c = compare(lmp.pe, lmp.f, ref.pe, ref.f);
  std::printf("spline N=%d: energy %.3g forces %.3g\n", tab.points, c.energy, c.force);
  EXPECT_LT(c.energy, 4e-13);
  EXPECT_LT(c.force, 2.5e-11);
  const Compare cb = against_body(body, lmp);
  EXPECT_LT(cb.energy, 4e-13);
  EXPECT_LT(cb.force, 2.5e-11);

  ex::PairTableOptions lin;
  lin.interpolation = "linear";
  const auto tl = ex::pair_tables(body, lin);
  const auto ll = with_tables(tl, dir, setup);
  const Compare cl = compare(ll.pe, ll.f, ref.pe, ref.f);
  std::printf("linear N=%d: energy %.3g forces %.3g\n", tl.points, cl.energy, cl.force);
  EXPECT_LT(cl.energy, 1.5e-6);
  EXPECT_LT(cl.force, 8e-6);
}

// Two species (types 1 and 2 at random, the same lj/cut for every pair): three tables, one per
// type pair, each with its own bonds.
TEST(exportPairTable, OneTablePerTypePair) {
  const auto setup = et::fcc(4, 0.03, 2);
  const auto ref = t::run_lammps(et::plus(setup, et::kLjPair));
  const auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  const auto tab = ex::pair_tables(body);
  ASSERT_EQ(tab.tables.size(), 3u);
  std::size_t entries = 0;
  for (const auto& p : tab.tables) {
    EXPECT_GT(p.entries, 0u) << p.keyword;
    entries += p.entries;
  }
  EXPECT_EQ(entries, body.nbonds());
  t::TempDir dir;
  const auto lmp = with_tables(tab, dir, setup);
  const Compare c = compare(lmp.pe, lmp.f, ref.pe, ref.f);
  EXPECT_LT(c.energy, 4e-13);
  EXPECT_LT(c.force, 2.5e-11);
}

namespace {

// E[exp(-k |r e + Z|)], Z ~ N(0, s^2 I) in 3D, in closed form: the distance rho = |r e + Z| has
// the density rho / (r s sqrt(2 pi)) [exp(-(rho - r)^2 / 2s^2) - exp(-(rho + r)^2 / 2s^2)].
double gauss_exp(double k, double r, double s) {
  auto I = [s](double mu) {  // int_0^inf rho exp(-(rho - mu)^2 / 2 s^2) d rho
    return s * s * std::exp(-mu * mu / (2 * s * s)) +
           mu * s * std::sqrt(M_PI / 2) * std::erfc(-mu / (s * std::sqrt(2.0)));
  };
  const double g = k * k * s * s / 2;
  return (std::exp(g - k * r) * I(r - k * s * s) - std::exp(g + k * r) * I(-r - k * s * s)) /
         (r * s * std::sqrt(2 * M_PI));
}

}  // namespace

// A thermal Morse body (covariance v I per atom, so S_b = 2 v I): the table holds the Gaussian
// average Phi(r) = E[phi(|r e + Z|)], compared with its closed form (the cutoff 8 r0 changes it by
// < 1e-20). The body's 5-point Gauss-Hermite rule is exact to degree 9: the difference relative
// to the well depth at s = 0.05 r0 (measured 1.5e-8, tolerance 5e-8).
TEST(exportPairTable, ThermalMorseMatchesTheClosedFormGaussianAverage) {
  const double d0 = 0.7, a = 3.0, r0 = 1.0, v = 0.00125;  // s = sqrt(2 v) = 0.05
  char pot[160];
  std::snprintf(pot, sizeof pot, "style='morse'\nd0=%g\nalpha=%g\nr0=%g\ncutoff=8.0\n", d0, a, r0);
  // An fcc crystal of nearest-neighbour distance ~ r0 (lattice constant sqrt 2), 4 x 4 x 4 cells.
  char lat[64];
  std::snprintf(lat, sizeof lat, "lattice fcc %.17g", 4.0 / std::pow(std::sqrt(2.0), 3));
  const auto ref =
      t::run_lammps({"units lj", "atom_style atomic", "boundary p p p", lat, "region box block 0 4 0 4 0 4",
                     "create_box 1 box", "create_atoms 1 box", "mass 1 1.0", "pair_style zero 1.0", "pair_coeff * *"});
  cg::body::BodyOptions bo;
  bo.horizon = 2.4;  // shells to 2.24 r0
  const auto body = cg::body::build_body(et::atoms_of(ref, pot, v), bo);
  const auto tab = ex::pair_tables(body);
  ASSERT_EQ(tab.tables.size(), 1u);
  const auto& p = tab.tables[0];
  EXPECT_DOUBLE_EQ(p.variance, 2 * v);
  EXPECT_DOUBLE_EQ(p.hi, 2.4);
  const double s = std::sqrt(2 * v);
  double worst = 0;
  for (std::size_t i = 0; i < p.r.size(); i += 97) {
    const double r = p.r[i];
    if (r < 0.7) continue;
    const double exact =
        d0 * (std::exp(2 * a * r0) * gauss_exp(2 * a, r, s) - 2 * std::exp(a * r0) * gauss_exp(a, r, s));
    worst = std::max(worst, std::abs(p.e[i] - exact) / d0);
  }
  std::printf("thermal Morse: max |E_table - E_exact| / d0 = %.3g\n", worst);
  EXPECT_LT(worst, 5e-8);
}

namespace {

// LAMMPS with the exported table of a thermal LJ body (S_b = 2 v I) against the body's own
// energy and forces (nodal_energy_forces), atoms displaced from the mean positions (forces
// vanish at the perfect lattice; the body is evaluated at the same, unwrapped, positions).
Compare thermal_lj(const std::string& potential, double v) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0), et::kLjPair));
  const auto body = cg::body::build_body(et::atoms_of(ref, potential, v));
  const auto tab = ex::pair_tables(body);
  EXPECT_EQ(tab.tables.size(), 1u);
  EXPECT_DOUBLE_EQ(tab.tables[0].variance, 2 * v);
  t::TempDir dir;
  const auto lmp = with_tables(tab, dir, et::fcc(4, 0.05));
  std::vector<double> y = body.x;
  for (std::size_t i = 0; i < body.nodes(); ++i) {
    const Eigen::Vector3d d = body.box.minimum_image(
        Eigen::Vector3d(lmp.x[3 * i] - y[3 * i], lmp.x[3 * i + 1] - y[3 * i + 1], lmp.x[3 * i + 2] - y[3 * i + 2]));
    for (int c = 0; c < 3; ++c) y[3 * i + c] += d[c];
  }
  const auto ev = cg::body::nodal_energy_forces(body, y);
  return compare(lmp.pe, lmp.f, ev.energy, ev.force);
}

}  // namespace

// The body evaluates its Gauss-Hermite rule on the eigenvectors of S_b (here the coordinate
// axes), the table on axes along the bond: the same for bonds along an axis, a quadrature
// difference for the others (the body's own rule is orientation-dependent; along [110] it agrees
// with the axial rule to 2e-8, in general directions less). Measured at s = 0.032 sigma, atoms
// displaced by up to 0.05 sigma: shifted LJ energy 8.6e-8, forces 5.1e-4 (relative to the
// largest force; the same with N = 1e5 and with linear interpolation: not the table's error);
// plain lj/cut, whose energy jump at the cutoff the rule smears differently by orientation for
// bonds within ~3 s of it (the 2.45 sigma shell: 8e-4 per bond), energy 5.8e-5, forces 5.1e-4.
// Tolerances 3x.
TEST(exportPairTable, ThermalLjAgainstTheBody) {
  const std::string shifted = std::string(et::kLj) + "shift=true\n";
  const Compare cs = thermal_lj(shifted, 5e-4);
  std::printf("thermal shifted LJ table vs body: energy %.3g forces %.3g\n", cs.energy, cs.force);
  EXPECT_LT(cs.energy, 2.6e-7);
  EXPECT_LT(cs.force, 1.5e-3);
  const Compare cb = thermal_lj(et::kLj, 5e-4);
  std::printf("thermal LJ table vs body: energy %.3g forces %.3g\n", cb.energy, cb.force);
  EXPECT_LT(cb.energy, 1.8e-4);
  EXPECT_LT(cb.force, 1.5e-3);
}

// Anisotropic covariances are refused in the exact mode and projected, with the deviation
// reported, in isotropic_mean mode.
TEST(exportPairTable, AnisotropicCovariance) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0), et::kLjPair));
  auto aniso = et::atoms_of(ref, et::kLj, 5e-4);
  for (std::size_t k = 0; k < aniso.natoms(); ++k) aniso.covariance[9 * k] *= 1.0 + 0.1 * static_cast<double>(k % 3);
  const auto ab = cg::body::build_body(aniso);
  try {
    ex::pair_tables(ab);
    ADD_FAILURE() << "anisotropic covariance accepted";
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not isotropic"), std::string::npos) << e.what();
  }
  ex::PairTableOptions mean;
  mean.covariance = "isotropic_mean";
  const auto tm = ex::pair_tables(ab, mean);
  // S_b xx from 2v to 2.4v, yy = zz = 2v: mean 2.0667v ... deviation up to (2.4 - 2.0667) / 2.0667.
  EXPECT_NEAR(tm.tables[0].covariance_deviation, 0.1613, 0.002);
}

// Bodies whose bonds are not pair micropotentials are refused, naming the body and why.
TEST(exportPairTable, RefusesBodiesWithoutPairBonds) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  body.source = "lj.h5";
  auto grid = body;
  grid.kind = "homogenized";
  grid.family_of_bond.assign(grid.nbonds(), -1);
  try {
    ex::pair_tables(grid);
    ADD_FAILURE();
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("lj.h5: pair table: the bonds of a homogenized body are linear sub-bonds"),
              std::string::npos)
        << e.what();
  }
  auto eam = body;
  eam.embedded = true;
  EXPECT_THROW(ex::pair_tables(eam), cg::Error);
  ex::PairTableOptions bad;
  bad.inner = 3.0;
  EXPECT_THROW(ex::pair_tables(body, bad), cg::UsageError);
}

// A body missing bonds that LAMMPS' pair style would add (every pair within the cutoff) is
// refused: here the bonds beyond 2 sigma are removed, the cutoff stays 2.5.
TEST(exportPairTable, RefusesBodiesMissingPairs) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0), et::kLjPair));
  auto body = cg::body::build_body(et::atoms_of(ref, et::kLj));
  cg::body::Body cut = body;
  cut.offsets.assign(1, 0);
  cut.partner.clear();
  cut.zeta.clear();
  cut.f0.clear();
  cut.C.clear();
  cut.family_of_bond.clear();
  for (std::size_t i = 0; i < body.nodes(); ++i) {
    for (auto k = static_cast<std::size_t>(body.offsets[i]); k < static_cast<std::size_t>(body.offsets[i + 1]); ++k) {
      if (Eigen::Vector3d(body.zeta[3 * k], body.zeta[3 * k + 1], body.zeta[3 * k + 2]).norm() > 2.0) continue;
      cut.partner.push_back(body.partner[k]);
      cut.zeta.insert(cut.zeta.end(), body.zeta.begin() + 3 * k, body.zeta.begin() + 3 * k + 3);
      cut.f0.insert(cut.f0.end(), body.f0.begin() + 3 * k, body.f0.begin() + 3 * k + 3);
      cut.C.insert(cut.C.end(), body.C.begin() + 9 * k, body.C.begin() + 9 * k + 9);
      cut.family_of_bond.push_back(body.family_of_bond[k]);
    }
    cut.offsets.push_back(static_cast<std::int64_t>(cut.partner.size()));
  }
  try {
    ex::pair_tables(cut);
    ADD_FAILURE();
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("not every pair within the table's cutoff"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(ex::pair_tables(body));
}
