// Rescaling the horizon (cg::rescale): invariance of homogeneous strain energies, elastic
// tensor and long-wave sound speed; the 1D dispersion law omega'^2(k) = eps^2 omega^2(k/eps);
// PD parameters; bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/rescale/rescale.hpp"

using namespace cg;
using namespace cg::body;
using namespace cg::rescale;

namespace {
const double kA = 1.5874010519681994;

Body homogenized_fcc() {
  AtomSet s;
  s.units = "lj";
  s.box.len = {3 * kA, 3 * kA, 3 * kA};
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (const auto& b : basis) {
          s.mean.insert(s.mean.end(), {(i + b[0]) * kA, (j + b[1]) * kA, (k + b[2]) * kA});
          s.mass.push_back(1.0);
          s.species.push_back(1);
        }
  s.covariance.assign(3 * s.mean.size(), 0.0);
  s.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n";
  const Body atoms = build_body(s);
  homogenize::Weighting phi("cosine", {kA / 2, kA / 2, kA / 2}, 3);
  homogenize::HomogenizeOptions opt;
  opt.spacing = {kA / 2, kA / 2, kA / 2};
  return homogenize::homogenize_body(atoms, phi, opt);
}

Body homogenized_chain(double h, double M, double mu) {
  AtomSet s;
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
  homogenize::Weighting phi("gaussian", {1.2 * h, 1, 1}, 1);
  homogenize::HomogenizeOptions opt;
  opt.spacing = {h / 4, 0, 0};
  return homogenize::homogenize_body(build_body(s), phi, opt);
}
}  // namespace

// Strain energy of every homogeneous deformation is invariant: nonlinear (family) to 1e-12
// (identical pair energies, eps * (xi/eps) round-off only) and linearized node-pair bonds
// (the re-split keeps the second moments exactly) to 1e-12; the elastic tensor, hence every
// long-wave sound speed, likewise.
TEST(rescale_Invariance, HomogeneousEnergyElasticTensorAndSoundSpeedInvariant) {
  const Body b = homogenized_fcc();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.06, 0.06);
  for (double factor : {2.0, 1.37}) {
    RescaleOptions opt;
    opt.horizon = factor * b.horizon;
    const Body r = rescale_body(b, opt);
    EXPECT_EQ(r.kind, "rescaled");
    EXPECT_DOUBLE_EQ(r.horizon, factor * b.horizon);
    EXPECT_EQ(r.mass, b.mass);
    for (int m = 0; m < 3; ++m) {
      Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) F(i, j) += u(rng);
      const double U = homogeneous_energy(b, F);
      EXPECT_NEAR(homogeneous_energy(r, F), U, 1e-12 * std::abs(U));
      const Eigen::Matrix3d H = F - Eigen::Matrix3d::Identity();
      const double L = linear_homogeneous_energy(b, H);
      EXPECT_NEAR(linear_homogeneous_energy(r, H), L, 1e-12 * std::abs(L));
    }
    const auto c0 = elastic_tensor(b), c1 = elastic_tensor(r);
    EXPECT_LT((c0 - c1).cwiseAbs().maxCoeff(), 1e-12 * c0.cwiseAbs().maxCoeff());
    const auto p0 = pd_parameters(b, 0.1), p1 = pd_parameters(r, 0.1);
    EXPECT_NEAR(p1.sound_longitudinal, p0.sound_longitudinal, 1e-12 * p0.sound_longitudinal);
    EXPECT_NEAR(p1.K, p0.K, 1e-12 * p0.K);
    // PMB c = 18K/(pi delta^4): c' = eps^4 c with eps = delta/delta'.
    const double eps = 1 / factor;
    EXPECT_NEAR(p1.pmb_c, std::pow(eps, 4) * p0.pmb_c, 1e-12 * p0.pmb_c);
    EXPECT_NEAR(p1.s0, std::sqrt(5 * 0.1 / (9 * p1.K * r.horizon)), 1e-14);
  }
}

// 1D: omega'^2(kappa) = eps^2 omega^2(kappa/eps), from the family (continuum) and, for the
// commensurate eps = 1/2 and 1/3 (bonds land on nodes), from the node-pair bonds. 1e-12.
TEST(rescale_Invariance, ChainDispersionTransformsWithEps) {
  const double h = 1, M = 2, mu = 3;
  const Body b = homogenized_chain(h, M, mu);
  for (double factor : {2.0, 3.0, 1.6}) {
    RescaleOptions opt;
    opt.horizon = factor * b.horizon;
    const Body r = rescale_body(b, opt);
    const double eps = 1 / factor;
    for (double k : {0.2, 0.9, 1.7}) {
      for (std::size_t I : {std::size_t{0}, std::size_t{5}, std::size_t{77}}) {
        const double w0 = family_omega2_1d(b, I, k / eps), w1 = family_omega2_1d(r, I, k);
        EXPECT_NEAR(w1, eps * eps * w0, 1e-12 * w0) << "factor " << factor << " node " << I;
        if (factor != 1.6) {
          double s = 0;
          for (auto e = static_cast<std::size_t>(r.offsets[I]); e < static_cast<std::size_t>(r.offsets[I + 1]); ++e)
            s += r.volume[static_cast<std::size_t>(r.partner[e])] * r.C[9 * e] * (1 - std::cos(k * r.zeta[3 * e]));
          EXPECT_NEAR(s / (r.mass[I] / r.volume[I]), w1, 1e-12 * w1);
        }
      }
      // and the exact chain law, rescaled: eps^2 2 mu (1 - cos(k h/eps))/M
      EXPECT_NEAR(family_omega2_1d(r, 3, k), eps * eps * 2 * mu * (1 - std::cos(k * h / eps)) / M, 1e-10);
    }
    // Bond-based law C'(xi') = eps^(d+2) C(eps xi') for the node-pair bonds of node 0 (d = 1):
    // with the delta families here, the per-bond C at zeta' = zeta/eps is eps^2 times the
    // original at zeta (the eps^-d of the delta density cancels eps^d). Commensurate eps only.
    if (factor != 1.6) {
      for (auto e = static_cast<std::size_t>(b.offsets[0]); e < static_cast<std::size_t>(b.offsets[1]); ++e) {
        bool found = false;
        for (auto f = static_cast<std::size_t>(r.offsets[0]); f < static_cast<std::size_t>(r.offsets[1]); ++f)
          if (std::abs(r.zeta[3 * f] - b.zeta[3 * e] / eps) < 1e-9) {
            EXPECT_NEAR(r.C[9 * f], eps * eps * b.C[9 * e], 1e-12 * std::abs(b.C[9 * e]));
            found = true;
          }
        EXPECT_TRUE(found) << "no rescaled bond at " << b.zeta[3 * e] / eps;
      }
    }
    // 1D PD parameters: EA = mu h (the chain's axial stiffness), c = 2E/(A delta'^2).
    const auto p = pd_parameters(r, 0.5, 1.0);
    EXPECT_NEAR(p.EA, mu * h, 1e-12 * mu * h);
    EXPECT_NEAR(p.pmb_c, 2 * p.E / (r.horizon * r.horizon), 1e-12 * p.pmb_c);
    EXPECT_NEAR(p.s0, std::sqrt(3 * 0.5 / (p.E * r.horizon)), 1e-14);
    EXPECT_NEAR(p.sound_longitudinal, h * std::sqrt(mu / M), 1e-12);
  }
}

TEST(rescale_BadInput, HorizonBelowSpacingAndAtomisticBody) {
  const Body b = homogenized_chain(1, 1, 1);
  RescaleOptions opt;
  opt.horizon = 0.2;  // spacing 0.25
  try {
    rescale_body(b, opt);
    ADD_FAILURE() << "a horizon below the node spacing was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("node spacing"), std::string::npos) << e.what();
  }
  opt.horizon = -1;
  EXPECT_THROW(rescale_body(b, opt), UsageError);
  Body atoms = b;
  atoms.grid_shape = {0, 0, 0};
  atoms.kind = "atomistic";
  opt.horizon = 2;
  EXPECT_THROW(rescale_body(atoms, opt), UsageError);
}
