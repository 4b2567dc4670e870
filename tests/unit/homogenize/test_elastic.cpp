// fcc Lennard-Jones at T = 0: C11, C12, C44 of the homogenized body (analytic, from its bond
// tensors) equal the atomistic ones from LAMMPS finite-strain energies to 1e-6 relative.
#include <gtest/gtest.h>

#include <cmath>

#include "cg/body/body.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::body;

namespace {
const int kCells = 3;

std::vector<std::string> lattice() {
  return {"units lj",
          "atom_style atomic",
          "boundary p p p",
          "lattice fcc 1.0",
          "region box prism 0 3 0 3 0 3 0 0 0 units lattice",
          "create_box 1 box",
          "create_atoms 1 box",
          "mass 1 1.0"};
}
const std::vector<std::string> kPair = {"pair_style lj/cut 2.0", "pair_coeff * * 1.0 1.0"};

// LAMMPS' energy of the crystal deformed by F (atoms at the same fractional coordinates).
// Energies are rotation invariant, so F is replaced by R of F = QR (upper triangular, as
// LAMMPS' box matrix).
double lammps_energy(const Eigen::Matrix3d& F, double L) {
  Eigen::HouseholderQR<Eigen::Matrix3d> qr(F);
  Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
  for (int i = 0; i < 3; ++i)
    if (R(i, i) < 0) R.row(i) *= -1;
  auto c = lattice();
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "change_box all x final 0 %.17g y final 0 %.17g z final 0 %.17g xy final %.17g xz final %.17g yz final "
                "%.17g remap units box",
                R(0, 0) * L, R(1, 1) * L, R(2, 2) * L, R(0, 1) * L, R(0, 2) * L, R(1, 2) * L);
  c.push_back(buf);
  c.insert(c.end(), kPair.begin(), kPair.end());
  return cg::testing::run_lammps(c).pe;
}

// Central second differences with Richardson extrapolation (steps 2e-3, 1e-3): truncation
// O(e^4) ~ 1e-8 relative; LAMMPS' energies carry ~2e-14 relative summation noise (measured:
// |E_lammps - E_body| ~ 2e-11 absolute for 108 atoms), i.e. ~1e-8 relative after dividing by
// e^2. Smaller steps (2e-4) make that noise 1e-6 and are not usable for a 1e-6 check.
template <class Fn>
double d2(Fn E, double e) {
  auto D = [&](double h) { return (E(h) - 2 * E(0) + E(-h)) / (h * h); };
  return (4 * D(e / 2) - D(e)) / 3;
}
template <class Fn>
double d2mixed(Fn E, double e) {
  auto D = [&](double h) { return (E(h, h) - E(h, -h) - E(-h, h) + E(-h, -h)) / (4 * h * h); };
  return (4 * D(e / 2) - D(e)) / 3;
}
}  // namespace

TEST(homogenize_ElasticConstants, HomogenizedFccLjEqualsLammps) {
  auto c = lattice();
  c.insert(c.end(), kPair.begin(), kPair.end());
  const auto ref = cg::testing::run_lammps(c);
  const double L = ref.box.len[0], V = ref.box.volume();
  AtomSet a;
  a.units = "lj";
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 1.0);
  a.species = ref.type;
  a.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n";
  const Body atoms = build_body(a);
  const double cell = L / kCells;
  homogenize::Weighting phi("cubic_spline", {cell / 2, cell / 2, cell / 2}, 3);
  homogenize::HomogenizeOptions opt;
  opt.spacing = {cell, cell, cell};  // node spacing = lattice constant (> nearest-neighbour distance)
  const Body hom = homogenize::homogenize_body(atoms, phi, opt);
  const auto ct = elastic_tensor(hom);
  const double C11 = ct(0, 0), C12 = ct(0, 4), C44 = 0.25 * (ct(1, 1) + ct(1, 3) + ct(3, 1) + ct(3, 3));

  const double e = 2e-3;
  auto diag = [&](double x, double y) {
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 0) += x;
    F(1, 1) += y;
    return lammps_energy(F, L);
  };
  auto shear = [&](double g) {
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 1) = F(1, 0) = g / 2;
    return lammps_energy(F, L);
  };
  const double L11 = d2([&](double x) { return diag(x, 0); }, e) / V;
  const double L12 = d2mixed(diag, e) / V;
  const double L44 = d2(shear, e) / V;
  std::printf("C11 %.10g (LAMMPS %.10g)  C12 %.10g (%.10g)  C44 %.10g (%.10g)\n", C11, L11, C12, L12, C44, L44);
  EXPECT_NEAR(C11, L11, 1e-6 * std::abs(L11));
  EXPECT_NEAR(C12, L12, 1e-6 * std::abs(L12));
  EXPECT_NEAR(C44, L44, 1e-6 * std::abs(L44));
  // Cubic symmetry of the body's tensor (1e-10): a check on the bond re-discretization.
  EXPECT_NEAR(ct(4, 4), C11, 1e-10 * C11);
  EXPECT_NEAR(ct(8, 8), C11, 1e-10 * C11);
}
