// Potentials: derivatives vs finite differences; energies, forces and pressure vs LAMMPS.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"
#include "cg/potential/potential.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::potential;

namespace {
const std::string kPot = "/usr/share/lammps/potentials/";

void check_derivatives(const Potential& p, int ti, int tj, double r0, double r1) {
  // Central differences, h = 1e-5: truncation ~h^2 |f'''| and round-off ~eps |f|/h; 1e-6 relative
  // to the scale of the derivative is well above both and far below any real error.
  const double h = 1e-5;
  for (int k = 0; k <= 10; ++k) {
    const double r = r0 + (r1 - r0) * (k + 0.37) / 11.0;
    const Radial c = p.pair(ti, tj, r), a = p.pair(ti, tj, r + h), b = p.pair(ti, tj, r - h);
    const double scale1 = std::abs(c.d1) + std::abs(c.v) / r + 1e-3;
    const double scale2 = std::abs(c.d2) + std::abs(c.d1) / r + 1e-3;
    EXPECT_NEAR(c.d1, (a.v - b.v) / (2 * h), 1e-6 * scale1) << p.style() << " r=" << r;
    EXPECT_NEAR(c.d2, (a.d1 - b.d1) / (2 * h), 1e-5 * scale2) << p.style() << " r=" << r;
    EXPECT_NEAR(p.fpair(ti, tj, r), -c.d1 / r, 1e-14 * std::abs(c.d1 / r) + 1e-300);
  }
}

// ours vs LAMMPS on the same configuration: energy, forces, pressure tensor, 1e-10 relative
// (LAMMPS and we evaluate identical formulas; differences are summation order round-off).
void compare_with_lammps(const std::string& toml, const std::vector<std::string>& setup, const std::string& units) {
  auto pot = make_potential_from_toml(toml, "test");
  auto ref = cg::testing::run_lammps(setup);
  ASSERT_GT(ref.natoms(), 0u);
  auto nl = build_neighbours(ref.box, ref.x, pot->cutoff(), pot->topology());
  auto ev = evaluate(*pot, nl, ref.type);
  EXPECT_NEAR(ev.energy, ref.pe, 1e-10 * std::abs(ref.pe)) << toml;
  double fmax = 0;
  for (double v : ref.f) fmax = std::max(fmax, std::abs(v));
  ASSERT_GT(fmax, 0);
  double worst = 0;
  for (std::size_t i = 0; i < ref.f.size(); ++i) worst = std::max(worst, std::abs(ev.force[i] - ref.f[i]));
  EXPECT_LT(worst, 1e-10 * fmax) << toml;
  const double V = ref.box.volume(), conv = cg::units(units).nktv2p;
  const int ij[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  double pscale = 0;
  for (double v : ref.p) pscale = std::max(pscale, std::abs(v));
  for (int k = 0; k < 6; ++k)
    EXPECT_NEAR(ev.virial(ij[k][0], ij[k][1]) / V * conv, ref.p[k], 1e-10 * pscale) << toml << " component " << k;
}
}  // namespace

TEST(potential, LjDerivativesAndForm) {
  auto p = make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n", "t");
  check_derivatives(*p, 1, 1, 0.9, 2.4);
  const double r = std::pow(2.0, 1.0 / 6.0);
  EXPECT_NEAR(p->pair(1, 1, r).v, -1.0, 1e-14);  // minimum -epsilon at 2^(1/6) sigma
  EXPECT_NEAR(p->pair(1, 1, r).d1, 0.0, 1e-13);
  EXPECT_EQ(p->pair(1, 1, 2.5).v, 0.0);
  auto s = make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\nshift=true\n", "t");
  EXPECT_NEAR(s->pair(1, 1, 2.5 - 1e-12).v, 0.0, 1e-10);
}

TEST(potential, MorseHarmonicDerivatives) {
  auto m = make_potential_from_toml("style='morse'\nd0=0.34\nalpha=1.3\nr0=2.6\ncutoff=6.0\n", "t");
  check_derivatives(*m, 1, 1, 1.8, 5.9);
  EXPECT_NEAR(m->pair(1, 1, 2.6).v, -0.34, 1e-14);
  auto h = make_potential_from_toml("style='harmonic'\nspring=2.0\nr0=1.0\n", "t");
  check_derivatives(*h, 1, 1, 0.5, 1.5);
  EXPECT_DOUBLE_EQ(h->pair(1, 1, 1.5).v, 0.25);
  EXPECT_EQ(h->topology(), Topology::chain);
}

TEST(potential, EamDerivatives) {
  auto p = make_potential_from_toml("style='eam'\nfile='" + kPot + "Cu_u3.eam'\n", "t");
  // Avoid knots: d2 of a C1 cubic spline jumps there.
  check_derivatives(*p, 1, 1, 1.8, 4.9);
  const double h = 1e-6;
  for (double rho : {0.01, 0.03, 0.05}) {
    const Radial F = p->embedding(1, rho);
    EXPECT_NEAR(F.d1, (p->embedding(1, rho + h).v - p->embedding(1, rho - h).v) / (2 * h), 1e-6 * (std::abs(F.d1) + 1));
  }
}

TEST(potential, TableReproducesAnalyticLj) {
  cg::testing::TempDir dir;
  const auto file = dir / "lj.table";
  {
    std::ofstream o(file);
    o << "# LJ\n\nLJ\nN 2000 R 0.8 3.0\n\n";
    o.precision(17);
    for (int i = 0; i < 2000; ++i) {
      const double r = 0.8 + 2.2 * i / 1999.0, s6 = std::pow(r, -6);
      o << i + 1 << " " << r << " " << 4 * (s6 * s6 - s6) << " " << 4 * (12 * s6 * s6 - 6 * s6) / r << "\n";
    }
  }
  auto t = make_potential_from_toml("style='table'\nfile='" + file.string() + "'\nkeyword='LJ'\ncutoff=2.5\n", "t");
  auto lj = make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n", "t");
  // Cubic-spline interpolation error on a 1.1e-3 grid: ~h^4 |f''''| / 384 < 1e-7 for r > 0.9.
  for (double r = 0.9; r < 2.49; r += 0.0137) {
    EXPECT_NEAR(t->pair(1, 1, r).v, lj->pair(1, 1, r).v, 1e-7 * (1 + std::abs(lj->pair(1, 1, r).v)));
    EXPECT_NEAR(t->pair(1, 1, r).d1, lj->pair(1, 1, r).d1, 1e-6 * (1 + std::abs(lj->pair(1, 1, r).d1)));
  }
  EXPECT_THROW(make_potential_from_toml("style='table'\nfile='" + file.string() + "'\nkeyword='NO'\n", "t"), Error);
}

TEST(potential, BadInputsAreRefusedClearly) {
  try {
    make_potential_from_toml("style='tersoff'\nfile='x'\n", "traj.h5:/parameters/potential");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("non-central"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make_potential_from_toml("style='foo'\n", "t"), UsageError);
  EXPECT_THROW(make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\n", "t"), UsageError);  // no cutoff
  EXPECT_THROW(make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\ncolor=1\n", "t"),
               UsageError);
  EXPECT_THROW(make_potential_from_toml("style='eam/alloy'\nfile='" + kPot + "Cu_mishin1.eam.alloy'\n", "t"),
               UsageError);
  EXPECT_THROW(
      make_potential_from_toml("style='eam/alloy'\nfile='" + kPot + "Cu_mishin1.eam.alloy'\nelements=['Xx']\n", "t"),
      UsageError);
  EXPECT_THROW(make_potential_from_toml("style='eam'\nfile='/nonexistent.eam'\n", "t"), Error);
  EXPECT_THROW(make_potential_from_toml("", "t"), UsageError);
  EXPECT_FALSE(list_styles_text().empty());
}

TEST(potential, WrappedTableIsAccepted) {
  auto p = make_potential_from_toml("[potential]\nstyle='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n", "t");
  EXPECT_EQ(p->style(), "lj/cut");
}

TEST(potential_lammps, LjCutOrthogonal) {
  compare_with_lammps(
      "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n",
      [] {
        auto c = cg::testing::fcc_commands("lj", 1.0, 4, 0, 0, 0, 0.05);
        c.push_back("pair_style lj/cut 2.5");
        c.push_back("pair_coeff * * 1.0 1.0");
        return c;
      }(),
      "lj");
}

TEST(potential_lammps, LjCutShiftedTriclinic) {
  compare_with_lammps(
      "style='lj/cut'\nepsilon=0.7\nsigma=1.1\ncutoff=2.2\nshift=true\n",
      [] {
        auto c = cg::testing::fcc_commands("lj", 1.0, 4, 0.5, -0.3, 0.2, 0.05);
        c.push_back("pair_style lj/cut 2.2");
        c.push_back("pair_coeff * * 0.7 1.1");
        c.push_back("pair_modify shift yes");
        return c;
      }(),
      "lj");
}

TEST(potential_lammps, Morse) {
  compare_with_lammps(
      "style='morse'\nd0=0.3429\nalpha=1.3588\nr0=2.866\ncutoff=6.0\n",
      [] {
        auto c = cg::testing::fcc_commands("metal", 3.615, 3, 0.3, 0, 0, 0.1);
        c.push_back("pair_style morse 6.0");
        c.push_back("pair_coeff * * 0.3429 1.3588 2.866");
        return c;
      }(),
      "metal");
}

TEST(potential_lammps, EamFuncflTriclinic) {
  compare_with_lammps(
      "style='eam'\nfile='" + kPot + "Cu_u3.eam'\n",
      [] {
        auto c = cg::testing::fcc_commands("metal", 3.615, 3, 0.4, 0.2, -0.3, 0.1);
        c.push_back("pair_style eam");
        c.push_back("pair_coeff * * " + kPot + "Cu_u3.eam");
        return c;
      }(),
      "metal");
}

TEST(potential_lammps, EamAlloy) {
  compare_with_lammps(
      "style='eam/alloy'\nfile='" + kPot + "Cu_mishin1.eam.alloy'\nelements=['Cu']\n",
      [] {
        auto c = cg::testing::fcc_commands("metal", 3.615, 3, 0, 0, 0, 0.1);
        c.push_back("pair_style eam/alloy");
        c.push_back("pair_coeff * * " + kPot + "Cu_mishin1.eam.alloy Cu");
        return c;
      }(),
      "metal");
}

TEST(potential_lammps, EamFsTwoElements) {
  compare_with_lammps(
      "style='eam/fs'\nfile='" + kPot + "AlFe_mm.eam.fs'\nelements=['Al','Fe']\n",
      [] {
        auto c = cg::testing::fcc_commands("metal", 4.05, 3, 0, 0, 0, 0.1, 2);
        c.push_back("pair_style eam/fs");
        c.push_back("pair_coeff * * " + kPot + "AlFe_mm.eam.fs Al Fe");
        return c;
      }(),
      "metal");
}

TEST(potential_lammps, EamAlloyTwoElements) {
  compare_with_lammps(
      "style='eam/alloy'\nfile='" + kPot + "CuNi.eam.alloy'\nelements=['Ni','Cu']\n",
      [] {
        auto c = cg::testing::fcc_commands("metal", 3.6, 3, 0.2, 0, 0, 0.1, 2);
        c.push_back("pair_style eam/alloy");
        c.push_back("pair_coeff * * " + kPot + "CuNi.eam.alloy Ni Cu");
        return c;
      }(),
      "metal");
}

TEST(potential_neighbours, SmallBoxManyImagesMatchesBruteForce) {
  // A 2-atom cell much smaller than the cutoff: the list must hold every image once.
  Box b;
  b.len = {1.3, 1.1, 1.7};
  b.xy = 0.4;
  b.xz = -0.2;
  b.yz = 0.3;
  std::vector<double> x = {0.1, 0.2, 0.3, 0.8, 0.5, 1.2};
  const double rc = 3.1;
  auto nl = build_neighbours(b, x, rc);
  // brute force count over images
  std::size_t count = 0;
  const Eigen::Matrix3d H = b.h();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int a = -8; a <= 8; ++a)
        for (int c = -8; c <= 8; ++c)
          for (int d = -8; d <= 8; ++d) {
            Eigen::Vector3d r =
                Eigen::Vector3d(x[3 * j] - x[3 * i], x[3 * j + 1] - x[3 * i + 1], x[3 * j + 2] - x[3 * i + 2]) +
                H * Eigen::Vector3d(a, c, d);
            if (r.norm() < rc && r.norm() > 0) ++count;
          }
  EXPECT_EQ(2 * nl.size(), count);
}

TEST(potential_lammps, PairTableSpline) {
  // LAMMPS re-tabulates the file (pair_style table spline N, from a spline of the file) while we
  // evaluate the spline of the file directly: on this smooth, dense table the two agree to ~1e-11
  // (measured 1e-13 energy, 7e-12 forces); 1e-10 relative leaves room for round-off only.
  cg::testing::TempDir dir;
  const auto file = dir / "lj.table";
  {
    std::ofstream o(file);
    o << "# LJ\n\nLJ\nN 2000 R 0.8 3.0\n\n";
    o.precision(17);
    for (int i = 0; i < 2000; ++i) {
      const double r = 0.8 + 2.2 * i / 1999.0, s6 = std::pow(r, -6);
      o << i + 1 << " " << r << " " << 4 * (s6 * s6 - s6) << " " << 4 * (12 * s6 * s6 - 6 * s6) / r << "\n";
    }
  }
  auto pot = make_potential_from_toml("style='table'\nfile='" + file.string() + "'\nkeyword='LJ'\ncutoff=2.5\n", "t");
  auto c = cg::testing::fcc_commands("lj", 1.0, 4, 0, 0, 0, 0.05);
  c.push_back("pair_style table spline 10000");
  c.push_back("pair_coeff * * " + file.string() + " LJ 2.5");
  const auto ref = cg::testing::run_lammps(c);
  auto nl = build_neighbours(ref.box, ref.x, pot->cutoff());
  auto ev = evaluate(*pot, nl, ref.type);
  EXPECT_NEAR(ev.energy, ref.pe, 1e-10 * std::abs(ref.pe));
  double fmax = 0, worst = 0;
  for (std::size_t i = 0; i < ref.f.size(); ++i) {
    fmax = std::max(fmax, std::abs(ref.f[i]));
    worst = std::max(worst, std::abs(ev.force[i] - ref.f[i]));
  }
  std::printf("pair table vs LAMMPS table spline 10000: |dE/E| = %.2e, max|dF|/max|F| = %.2e\n",
              std::abs(ev.energy - ref.pe) / std::abs(ref.pe), worst / fmax);
  EXPECT_LT(worst, 1e-10 * fmax);
}
