// Homogenizing an EAM body (linearized force-constant bonds, direct sums).
#include <gtest/gtest.h>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/rescale/rescale.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::body;

namespace {
const std::string kFile = "/usr/share/lammps/potentials/Cu_u3.eam";

struct Fixture {
  Body body;
};

Fixture make(int cells) {
  auto c = cg::testing::fcc_commands("metal", 3.615, cells, 0, 0, 0, 0);
  c.push_back("pair_style eam");
  c.push_back("pair_coeff * * " + kFile);
  const auto ref = cg::testing::run_lammps(c);
  AtomSet a;
  a.units = "metal";
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 63.546);
  a.species = ref.type;
  a.potential = "style='eam'\nfile='" + kFile + "'\n";
  return {build_body(a)};
}
}  // namespace

// Homogenized EAM body (linear bonds spread with direct sums): mass (1e-12), the linearized
// homogeneous energy and elastic tensor (1e-10) of the atomistic bond model are kept.
TEST(homogenize_Eam, KeepsLinearEnergyAndElasticTensor) {
  const Fixture f = make(3);
  const double a = 3.615;
  homogenize::Weighting phi("cosine", {a / 2, a / 2, a / 2}, 3);
  homogenize::HomogenizeOptions opt;
  opt.spacing = {a / 2, a / 2, a / 2};
  const Body h = homogenize::homogenize_body(f.body, phi, opt);
  EXPECT_TRUE(h.embedded);
  EXPECT_NEAR(h.total_mass(), f.body.total_mass(), 1e-12 * f.body.total_mass());
  Eigen::Matrix3d H;
  H << 0.01, -0.004, 0.002, 0.003, -0.006, 0.001, 0.0, 0.002, 0.005;
  const double L = linear_homogeneous_energy(f.body, H);
  EXPECT_NEAR(linear_homogeneous_energy(h, H), L, 1e-10 * std::abs(L));
  const auto c0 = elastic_tensor(f.body), c1 = elastic_tensor(h);
  EXPECT_LT((c0 - c1).cwiseAbs().maxCoeff(), 1e-10 * c0.cwiseAbs().maxCoeff());
  opt.method = "fft";
  EXPECT_THROW(homogenize::homogenize_body(f.body, phi, opt), UsageError);
}

// Rescaling linear force-constant bonds (EAM here; tdep bodies take the same path): each bond
// term moves to zeta/eps with g' = eps g, K' = eps^2 K and is re-split on the grid (moments 0-2
// kept), so the linearized homogeneous energy and the elastic tensor are unchanged (1e-10, as for
// pair families, tests/unit/rescale/test_rescale.cpp), at delta'/delta = 1.3 and 2.
TEST(homogenize_Eam, RescaledLinearBondsKeepEnergyAndElasticTensor) {
  const Fixture f = make(3);
  const double a = 3.615;
  homogenize::Weighting phi("cosine", {a / 2, a / 2, a / 2}, 3);
  homogenize::HomogenizeOptions opt;
  opt.spacing = {a / 2, a / 2, a / 2};
  const Body h = homogenize::homogenize_body(f.body, phi, opt);
  Eigen::Matrix3d H;
  H << 0.01, -0.004, 0.002, 0.003, -0.006, 0.001, 0.0, 0.002, 0.005;
  const double L = linear_homogeneous_energy(h, H);
  const auto c0 = elastic_tensor(h);
  for (double ratio : {1.3, 2.0}) {
    rescale::RescaleOptions ro;
    ro.horizon = ratio * h.horizon;
    const Body r = rescale::rescale_body(h, ro);
    EXPECT_TRUE(r.embedded);
    EXPECT_NEAR(r.horizon, ratio * h.horizon, 1e-12 * h.horizon);
    EXPECT_NEAR(linear_homogeneous_energy(r, H), L, 1e-10 * std::abs(L)) << ratio;
    EXPECT_LT((elastic_tensor(r) - c0).cwiseAbs().maxCoeff(), 1e-10 * c0.cwiseAbs().maxCoeff()) << ratio;
  }
}
