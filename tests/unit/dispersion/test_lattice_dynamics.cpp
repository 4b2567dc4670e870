// Lattice dynamics (cg::dispersion): chains against their closed forms, fcc crystals against
// elastic constants measured with LAMMPS finite strains, finite displacements through LAMMPS
// against the analytic force constants, the acoustic sum rule, a multi-atom cell against the
// folded primitive bands, and EAM (Cu_u3) through the same paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "cg/body/body.hpp"
#include "cg/core/units.hpp"
#include "cg/dispersion/lattice_dynamics.hpp"
#include "cg/md/lammps_session.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::dispersion;
using V3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

namespace {

body::AtomSet chain(int n, double h, const std::vector<double>& masses, double mu) {
  body::AtomSet s;
  s.units = "lj";
  s.dimension = 1;
  s.box.len = {n * h, 1, 1};
  s.box.periodic = {true, false, false};
  for (int k = 0; k < n; ++k) {
    s.mean.insert(s.mean.end(), {k * h, 0.5, 0.5});
    s.mass.push_back(masses[static_cast<std::size_t>(k) % masses.size()]);
    s.species.push_back(static_cast<int>(k % masses.size()) + 1);
  }
  s.covariance.assign(9 * static_cast<std::size_t>(n), 0.0);
  s.potential = "style='harmonic'\nspring=" + std::to_string(mu) + "\nr0=" + std::to_string(h) + "\n";
  return s;
}

std::vector<KPoint> chain_path(double a, int n) {
  PathSpec ps;
  ps.lattice = "chain";
  ps.a = a;
  return BrillouinPath(ps).sample(n);
}

md::MdSpec fcc_spec(const std::string& units, double a, int cells, const std::string& style, double mass) {
  md::MdSpec s;
  s.units = units;
  s.lattice = "fcc";
  s.a = a;
  s.replicate = {cells, cells, cells};
  s.masses = {mass};
  s.potential.style = style;
  if (style == "lj/cut") {
    s.potential.epsilon = 1;
    s.potential.sigma = 1;
    s.potential.cutoff = 2.5;
  } else {
    s.potential.file = cg::md::lammps_potentials_dir() + "/Cu_u3.eam";
  }
  s.timestep = units == "lj" ? 0.005 : 0.001;
  return s;
}

// LAMMPS on one conventional cell (periodic images): pressure tensor under a homogeneous strain.
std::array<double, 6> lammps_pressure(const md::MdSpec& s, double a, double exx, double gxy) {
  std::vector<std::string> c = {"units " + s.units,
                                "atom_style atomic",
                                "boundary p p p",
                                "lattice fcc 1.0",
                                "region box prism 0 1 0 1 0 1 0 0 0 units lattice",
                                "create_box 1 box",
                                "create_atoms 1 box",
                                "mass 1 " + std::to_string(s.masses[0])};
  char buf[256];
  // exact lattice constant in box units (lattice fcc 1.0 is a density in lj units)
  std::snprintf(buf, sizeof buf, "change_box all x final 0 %.17g y final 0 %.17g z final 0 %.17g remap units box", a, a,
                a);
  c.push_back(buf);
  std::snprintf(buf, sizeof buf, "change_box all x scale %.17g xy final %.17g remap units box", 1 + exx, gxy * a);
  c.push_back(buf);
  if (s.potential.style == "lj/cut") {
    c.push_back("pair_style lj/cut 2.5");
    c.push_back("pair_coeff * * 1.0 1.0");
  } else {
    c.push_back("pair_style eam");
    c.push_back("pair_coeff * * " + s.potential.file);
  }
  return cg::testing::run_lammps(c).p;
}

// Zero-pressure lattice constant by the secant method on LAMMPS' pressure (|P| < 1e-10 of C11).
double zero_pressure_a(const md::MdSpec& s, double a0, double a1) {
  auto P = [&](double a) {
    const auto p = lammps_pressure(s, a, 0, 0);
    return (p[0] + p[1] + p[2]) / 3;
  };
  double p0 = P(a0), p1 = P(a1);
  for (int it = 0; it < 40 && std::abs(a1 - a0) > 1e-14 * a1; ++it) {
    const double a2 = a1 - p1 * (a1 - a0) / (p1 - p0);
    a0 = a1, p0 = p1, a1 = a2, p1 = P(a1);
  }
  return a1;
}

struct Elastic {
  double C11 = 0, C44 = 0, rho = 0;
};
// C11 = -d pxx/d exx, C44 = -d pxy/d gamma_xy (central differences, strain 1e-5: truncation
// ~1e-10 relative, LAMMPS' virial round-off ~1e-10 after dividing by the strain), in energy/volume.
Elastic lammps_elastic(const md::MdSpec& s, double a) {
  const double e = 1e-5, nktv2p = cg::units(s.units).nktv2p;
  Elastic el;
  el.C11 = -(lammps_pressure(s, a, e, 0)[0] - lammps_pressure(s, a, -e, 0)[0]) / (2 * e) / nktv2p;
  el.C44 = -(lammps_pressure(s, a, 0, e)[3] - lammps_pressure(s, a, 0, -e)[3]) / (2 * e) / nktv2p;
  el.rho = 4 * lammps_masses(s)[0] / (a * a * a);  // LAMMPS' eam takes the mass from the file
  return el;
}

// max over the path of |D_a - D_b| (entries), relative to the largest |D_a| entry on the path.
double max_difference(const ForceConstants& a, const ForceConstants& b, const std::vector<KPoint>& pts) {
  double diff = 0, big = 0;
  for (const auto& p : pts) {
    const Eigen::MatrixXcd Da = dynamical_matrix(a, p.q), Db = dynamical_matrix(b, p.q);
    diff = std::max(diff, (Da - Db).cwiseAbs().maxCoeff());
    big = std::max(big, Da.cwiseAbs().maxCoeff());
  }
  return diff / big;
}

std::vector<KPoint> fcc_path(double a, int n) {
  PathSpec ps;
  ps.lattice = "fcc";
  ps.a = a;
  return BrillouinPath(ps).sample(n);
}
}  // namespace

// Nearest-neighbour chain (spring mu, mass M, spacing h): omega = 2 sqrt(mu/M) |sin(kappa h/2)|.
// From the analytic force constants of the harmonic potential (cg-body's bonds) and through
// LAMMPS' bond_style harmonic by finite displacements (a quadratic energy: central differences
// are exact, step 0.05 keeps position round-off below 1e-13). omega^2 to 1e-12 of its maximum,
// omega to 1e-12 relative away from q = 0.
TEST(dispersion_Chain, NearestNeighbourChainClosedForm) {
  const double h = 1.3, M = 2.0, mu = 3.0;
  const auto pts = chain_path(h, 101);
  BodyLatticeOptions bo;
  const ForceConstants an = body_force_constants(body::build_body(chain(16, h, {M}, mu)), bo);
  ASSERT_EQ(an.crystal.nbasis(), 1u);
  md::MdSpec s;
  s.units = "lj";
  s.lattice = "chain";
  s.a = h;
  s.replicate = {12, 1, 1};
  s.masses = {M};
  s.potential.style = "harmonic";
  s.potential.spring = mu;
  s.potential.r0 = h;
  s.timestep = 0.005;
  FdOptions fo;
  fo.displacement = 0.05;
  const ForceConstants fd = finite_displacement_force_constants(s, fo);
  for (const ForceConstants* fc : {&an, &fd}) {
    const Curve c = solve_bands(*fc, pts);
    ASSERT_EQ(c.nbranch, 1u);
    const double w2max = 4 * mu / M;
    for (std::size_t p = 0; p < pts.size(); ++p) {
      const double exact = 2 * std::sqrt(mu / M) * std::abs(std::sin(pts[p].q[0] * h / 2));
      EXPECT_NEAR(c.w(p, 0) * std::abs(c.w(p, 0)), exact * exact, 1e-12 * w2max) << fc->description;
      if (p > 0) {
        EXPECT_NEAR(c.w(p, 0), exact, 1e-12 * exact) << fc->description << " at k " << pts[p].k;
      }
    }
  }
  EXPECT_LT(fd.asr_violation(), 1e-12);
}

// Diatomic chain (masses M1, M2 alternating, spring mu, spacing h; cell 2h): a two-site basis,
//   omega^2 = mu (1/M1 + 1/M2) -+ mu sqrt((1/M1 + 1/M2)^2 - 4 sin^2(kappa h) / (M1 M2)), 1e-12.
TEST(dispersion_Chain, DiatomicChainTwoBranches) {
  const double h = 1.0, M1 = 1.0, M2 = 3.0, mu = 2.0;
  const ForceConstants fc = body_force_constants(body::build_body(chain(20, h, {M1, M2}, mu)), BodyLatticeOptions{});
  ASSERT_EQ(fc.crystal.nbasis(), 2u);
  const auto pts = chain_path(2 * h, 77);
  const Curve c = solve_bands(fc, pts);
  ASSERT_EQ(c.nbranch, 2u);
  const double s = 1 / M1 + 1 / M2, w2max = 2 * mu * s;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const double sk = std::sin(pts[p].q[0] * h), r = std::sqrt(s * s - 4 * sk * sk / (M1 * M2));
    std::vector<double> w2{c.w(p, 0) * std::abs(c.w(p, 0)), c.w(p, 1) * std::abs(c.w(p, 1))};
    std::sort(w2.begin(), w2.end());
    EXPECT_NEAR(w2[0], mu * (s - r), 1e-12 * w2max);
    EXPECT_NEAR(w2[1], mu * (s + r), 1e-12 * w2max);
  }
}

// fcc Lennard-Jones at zero pressure: along [100] the long-wave slopes are sqrt(C44/rho) (twice)
// and sqrt(C11/rho), C from LAMMPS finite strains (0.1%; measured ~1e-7, the strain differences'
// precision). Finite displacements through LAMMPS (4x4x4 supercell, wider than twice the
// cutoff; h = 1e-4 of the spacing: O(h^2) ~ 1e-8) agree with the analytic force constants:
// D(q) on the whole fcc path to 1e-6 of its largest entry. Acoustic sum rule: LAMMPS' forces
// sum to zero (raw violation < 1e-9), and omega^2 at q = 0 vanishes to 1e-12 of the maximum.
TEST(dispersion_Fcc, LennardJonesSlopesElasticConstantsAndFiniteDisplacements) {
  md::MdSpec s = fcc_spec("lj", 1.55, 4, "lj/cut", 1.0);
  s.a = zero_pressure_a(s, 1.54, 1.56);
  const Elastic el = lammps_elastic(s, s.a);
  const ForceConstants an = analytic_force_constants(s);
  const double kap = 1e-4 * 2 * kPi / s.a;
  Eigen::VectorXd w;
  Eigen::MatrixXcd e;
  eigen_modes(dynamical_matrix(an, V3(kap, 0, 0)), w, e);
  const double vT = std::sqrt(el.C44 / el.rho), vL = std::sqrt(el.C11 / el.rho);
  std::printf("a0 = %.12f  C11 = %.8f  C44 = %.8f  slopes %.8f %.8f %.8f  vT %.8f vL %.8f\n", s.a, el.C11, el.C44,
              w[0] / kap, w[1] / kap, w[2] / kap, vT, vL);
  EXPECT_NEAR(w[0] / kap, vT, 1e-3 * vT);
  EXPECT_NEAR(w[1] / kap, vT, 1e-3 * vT);
  EXPECT_NEAR(w[2] / kap, vL, 1e-3 * vL);

  FdOptions fo;
  fo.displacement = 1e-4 * s.a / std::cbrt(4.0);
  const ForceConstants fd = finite_displacement_force_constants(s, fo);
  EXPECT_LT(fd.asr_violation(), 1e-9);
  const double worst = max_difference(an, fd, fcc_path(s.a, 120));
  std::printf("finite displacements vs analytic: max |D_fd - D_an| / max |D_an| = %.3e\n", worst);
  EXPECT_LT(worst, 1e-6);
  eigen_modes(dynamical_matrix(fd, V3::Zero()), w, e);
  const Eigen::VectorXd w2 = w.cwiseProduct(w.cwiseAbs());
  eigen_modes(dynamical_matrix(fd, V3(2 * kPi / s.a, 0, 0)), w, e);
  EXPECT_LT(w2.cwiseAbs().maxCoeff(), 1e-12 * w.maxCoeff() * w.maxCoeff());
}

// A four-atom conventional cell (the whole cell as the Bloch period): its 12 branches at q are
// the primitive branches at q, q + (2 pi/a) x, y, z (band folding), 1e-10 relative.
TEST(dispersion_Fcc, ConventionalCellFoldsPrimitiveBands) {
  const md::MdSpec s = fcc_spec("lj", 1.5874, 1, "lj/cut", 1.0);
  const body::Body b = body::build_body(spec_atoms(s, {1, 1, 1}));
  BodyLatticeOptions box;
  box.cell = "box";
  const ForceConstants conv = body_force_constants(b, box), prim = body_force_constants(b, BodyLatticeOptions{});
  ASSERT_EQ(conv.crystal.nbasis(), 4u);
  ASSERT_EQ(prim.crystal.nbasis(), 1u);
  const double g = 2 * kPi / s.a;
  for (const V3& q : std::vector<V3>{V3(0.13, 0.41, -0.2) * g, V3(0.5, 0.5, 0.5) * g, V3(0.3, 0, 0) * g}) {
    Eigen::VectorXd w;
    Eigen::MatrixXcd e;
    eigen_modes(dynamical_matrix(conv, q), w, e);
    std::vector<double> folded;
    for (const V3& G : {V3(0, 0, 0), V3(g, 0, 0), V3(0, g, 0), V3(0, 0, g)}) {
      Eigen::VectorXd wp;
      eigen_modes(dynamical_matrix(prim, q + G), wp, e);
      folded.insert(folded.end(), wp.data(), wp.data() + 3);
    }
    std::sort(folded.begin(), folded.end());
    for (int i = 0; i < 12; ++i) EXPECT_NEAR(w[i], folded[static_cast<std::size_t>(i)], 1e-10 * folded.back());
  }
}

// EAM (Cu_u3) through the same paths: zero-pressure lattice constant, slopes along [100] against
// C11 and C44 from LAMMPS finite strains (0.1%), finite displacements (6x6x6 supercell, beyond
// twice the 2 x cutoff force-constant range) against cg-body's analytic EAM force constants
// (1e-6 of the largest D entry on the fcc path), and the sum rule.
TEST(dispersion_Fcc, EamCopperSlopesAndFiniteDisplacements) {
  md::MdSpec s = fcc_spec("metal", 3.615, 6, "eam", 63.546);
  s.a = zero_pressure_a(s, 3.60, 3.62);
  const Elastic el = lammps_elastic(s, s.a);
  const ForceConstants an = analytic_force_constants(s);
  const double kap = 1e-4 * 2 * kPi / s.a, ftm2v = cg::units("metal").ftm2v;
  Eigen::VectorXd w;
  Eigen::MatrixXcd e;
  eigen_modes(dynamical_matrix(an, V3(kap, 0, 0)), w, e);
  const double vT = std::sqrt(el.C44 / el.rho * ftm2v), vL = std::sqrt(el.C11 / el.rho * ftm2v);
  std::printf("Cu_u3 a0 = %.10f A  C11 = %.3f GPa  C44 = %.3f GPa  slopes %.6f %.6f %.6f  vT %.6f vL %.6f A/ps\n", s.a,
              el.C11 * 160.21766, el.C44 * 160.21766, w[0] / kap, w[1] / kap, w[2] / kap, vT, vL);
  EXPECT_NEAR(w[0] / kap, vT, 1e-3 * vT);
  EXPECT_NEAR(w[2] / kap, vL, 1e-3 * vL);
  FdOptions fo;
  fo.displacement = 1e-4;
  const ForceConstants fd = finite_displacement_force_constants(s, fo);
  EXPECT_LT(fd.asr_violation(), 1e-9);
  const double worst = max_difference(an, fd, fcc_path(s.a, 60));
  std::printf("EAM finite displacements vs analytic: %.3e\n", worst);
  EXPECT_LT(worst, 1e-6);
  eigen_modes(dynamical_matrix(an, V3(2 * kPi / s.a, 0, 0)), w, e);
  std::printf("Cu_u3 X point: %.4f %.4f %.4f THz\n", w[0] / (2 * kPi), w[1] / (2 * kPi), w[2] / (2 * kPi));
}
