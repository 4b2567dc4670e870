// Homogenization (cg::homogenize): invariance of total mass and of the strain energy of every
// homogeneous deformation, the 1D spring-mass chain dispersion for several weighting functions,
// FFT vs direct sums, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/homogenize/homogenize.hpp"

using namespace cg;
using namespace cg::body;
using namespace cg::homogenize;

namespace {

// fcc crystal, n^3 conventional cells of side a, origin shift `lo`.
AtomSet fcc(double a, int n, const std::string& pot, double lo = 0) {
  AtomSet s;
  s.units = "lj";
  s.box.lo = {lo, lo, lo};
  s.box.len = {n * a, n * a, n * a};
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis) {
          s.mean.push_back((i + b[0]) * a);
          s.mean.push_back((j + b[1]) * a);
          s.mean.push_back((k + b[2]) * a);
          s.mass.push_back(1.0);
          s.species.push_back(1);
        }
  s.covariance.assign(3 * s.mean.size(), 0.0);
  s.potential = pot;
  return s;
}

AtomSet chain(int n, double h, double M, double mu) {
  AtomSet s;
  s.units = "lj";
  s.dimension = 1;
  s.box.len = {n * h, 1, 1};
  for (int k = 0; k < n; ++k) {
    s.mean.insert(s.mean.end(), {k * h, 0.5, 0.5});
    s.mass.push_back(M);
    s.species.push_back(1);
  }
  s.covariance.assign(9 * static_cast<std::size_t>(n), 0.0);
  s.potential = "style='harmonic'\nspring=" + std::to_string(mu) + "\nr0=" + std::to_string(h) + "\n";
  return s;
}

const std::string kLj = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n";
const double kA = 1.5874010519681994;  // fcc at reduced density 1

std::vector<Eigen::Matrix3d> deformations() {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  std::vector<Eigen::Matrix3d> Fs;
  for (int m = 0; m < 4; ++m) {
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) F(r, c) += u(rng);
    Fs.push_back(F);
  }
  return Fs;
}

// Homogenization keeps total mass (1e-12: sums of normalized weights) and the nonlinear strain
// energy of every homogeneous deformation (1e-10: the same pair energies regrouped; round-off
// of a few thousand terms, plus FFT noise ~1e-15 dropped below 1e-14 of each field), and the
// node-pair bonds keep the linearized energy (moment-preserving split) and elastic tensor.
void check_invariance(const Body& atoms, const Body& hom) {
  EXPECT_NEAR(hom.total_mass(), atoms.total_mass(), 1e-12 * atoms.total_mass());
  EXPECT_NEAR(hom.total_volume(), atoms.total_volume(), 1e-12 * atoms.total_volume());
  for (const auto& F : deformations()) {
    const double Ua = homogeneous_energy(atoms, F), Uh = homogeneous_energy(hom, F);
    EXPECT_NEAR(Uh, Ua, 1e-10 * std::abs(Ua));
    const Eigen::Matrix3d H = F - Eigen::Matrix3d::Identity();
    const double La = linear_homogeneous_energy(atoms, H), Lh = linear_homogeneous_energy(hom, H);
    EXPECT_NEAR(Lh, La, 1e-10 * std::abs(La));
  }
  const auto ca = elastic_tensor(atoms), ch = elastic_tensor(hom);
  EXPECT_LT((ca - ch).cwiseAbs().maxCoeff(), 1e-10 * ca.cwiseAbs().maxCoeff());
}

}  // namespace

class homogenize_Kinds : public ::testing::TestWithParam<std::tuple<std::string, std::string, double>> {};

TEST_P(homogenize_Kinds, MassAndHomogeneousEnergyAreKept) {
  const auto [kind, method, spacing_cells] = GetParam();
  const Body atoms = build_body(fcc(kA, 3, kLj));
  const double h = spacing_cells * kA;
  Weighting phi(kind, {kA / 2 * 1.3, kA / 2 * 1.3, kA / 2 * 1.3}, 3);
  HomogenizeOptions opt;
  opt.spacing = {h, h, h};
  opt.method = method;
  HomogenizeReport rep;
  const Body hom = homogenize_body(atoms, phi, opt, &rep);
  EXPECT_EQ(rep.method, method);
  EXPECT_EQ(hom.kind, "homogenized");
  check_invariance(atoms, hom);
}

INSTANTIATE_TEST_SUITE_P(Phi, homogenize_Kinds,
                         ::testing::Values(std::make_tuple("tophat", "fft", 0.5), std::make_tuple("cosine", "fft", 0.5),
                                           std::make_tuple("gaussian", "direct", 0.5),
                                           std::make_tuple("cubic_spline", "direct", 1.0),
                                           std::make_tuple("tophat", "fft", 1.0),
                                           std::make_tuple("cosine", "direct", 1.0),
                                           std::make_tuple("gaussian", "fft", 1.0)));

TEST(homogenize_Invariance, ThermalBodyKeepsEnergy) {
  AtomSet a = fcc(kA, 2, "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\nshift=true\n");
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  for (std::size_t k = 0; k < a.natoms(); ++k)
    for (int c = 0; c < 3; ++c) a.covariance[9 * k + 4 * c] = 4e-4 * u(rng);
  BodyOptions bo;
  bo.quadrature = 3;
  const Body atoms = build_body(a, bo);
  Weighting phi("cosine", {kA / 2, kA / 2, kA / 2}, 3);
  HomogenizeOptions opt;
  opt.spacing = {kA / 2, kA / 2, kA / 2};
  opt.quadrature = 3;
  const Body hom = homogenize_body(atoms, phi, opt);
  for (const auto& F : deformations())
    EXPECT_NEAR(homogeneous_energy(hom, F, 3), homogeneous_energy(atoms, F, 3),
                1e-10 * std::abs(homogeneous_energy(atoms, F, 3)));
}

// With atoms on grid nodes the cloud-in-cell deposit is exact and FFT = direct sums (1e-12:
// FFT round-off relative to the largest field value).
TEST(homogenize_Invariance, FftEqualsDirectForOnGridAtoms) {
  const Body atoms = build_body(fcc(kA, 2, kLj, -kA / 4));  // atoms at cell centres of an a/2 grid
  Weighting phi("cubic_spline", {kA * 0.8, kA * 0.8, kA * 0.8}, 3);
  HomogenizeOptions opt;
  opt.spacing = {kA / 2, kA / 2, kA / 2};
  opt.method = "fft";
  const Body f = homogenize_body(atoms, phi, opt);
  opt.method = "direct";
  const Body d = homogenize_body(atoms, phi, opt);
  ASSERT_EQ(f.nodes(), d.nodes());
  for (std::size_t I = 0; I < f.nodes(); ++I) EXPECT_NEAR(f.mass[I], d.mass[I], 1e-12 * atoms.total_mass());
  ASSERT_EQ(f.nbonds(), d.nbonds());
  double cmax = 0, diff = 0;
  for (std::size_t e = 0; e < f.C.size(); ++e) {
    cmax = std::max(cmax, std::abs(d.C[e]));
    diff = std::max(diff, std::abs(f.C[e] - d.C[e]));
  }
  EXPECT_LT(diff, 1e-12 * cmax);
}

// docs/theory.md §4.3: the homogenized spring-mass chain keeps omega^2 = 2 mu (1 - cos kappa h)/M at every
// node for every phi (n(x) cancels). Node spacing h/4 (commensurate: bonds +-h land on nodes).
// 1e-10 relative: ratios of sums of the same normalized weights.
TEST(homogenize_Invariance, ChainDispersionForFourWeightings) {
  const double h = 1.0, M = 2.0, mu = 3.0;
  const Body atoms = build_body(chain(32, h, M, mu));
  for (const auto& [kind, width] : std::vector<std::pair<std::string, double>>{
           {"tophat", 0.5}, {"cosine", 1.3}, {"gaussian", 2.1}, {"cubic_spline", 1.7}}) {
    Weighting phi(kind, {width, 1, 1}, 1);
    HomogenizeOptions opt;
    opt.spacing = {h / 4, 0, 0};
    const Body hom = homogenize_body(atoms, phi, opt);
    for (double kh : {0.3, 1.1, 2.0, 3.1}) {
      const double exact = 2 * mu * (1 - std::cos(kh)) / M;
      for (std::size_t I = 0; I < hom.nodes(); ++I) {
        double s = 0;
        for (auto e = static_cast<std::size_t>(hom.offsets[I]); e < static_cast<std::size_t>(hom.offsets[I + 1]); ++e)
          s += hom.volume[static_cast<std::size_t>(hom.partner[e])] * hom.C[9 * e] *
               (1 - std::cos(kh * hom.zeta[3 * e] / h));
        const double w2 = s / (hom.mass[I] / hom.volume[I]);
        EXPECT_NEAR(w2, exact, 1e-10 * exact) << kind << " node " << I << " kappa h " << kh;
      }
    }
  }
}

// Coarser than the lattice (spacing 2h): not the full dispersion, but the long-wave limit
// (sound speed h sqrt(mu/M)) and homogeneous energies are kept (1e-10).
TEST(homogenize_Invariance, ChainCoarserThanLatticeKeepsLongWaves) {
  const double h = 1.0, M = 2.0, mu = 3.0;
  const Body atoms = build_body(chain(32, h, M, mu));
  Weighting phi("cosine", {2.0, 1, 1}, 1);
  HomogenizeOptions opt;
  opt.spacing = {2 * h, 0, 0};
  BodyOptions bo;
  const Body hom = homogenize_body(atoms, phi, opt);
  double stiff = 0, mass = 0;
  for (std::size_t I = 0; I < hom.nodes(); ++I) {
    mass += hom.mass[I];
    for (auto e = static_cast<std::size_t>(hom.offsets[I]); e < static_cast<std::size_t>(hom.offsets[I + 1]); ++e)
      stiff += 0.5 * hom.volume[I] * hom.volume[static_cast<std::size_t>(hom.partner[e])] * hom.C[9 * e] *
               hom.zeta[3 * e] * hom.zeta[3 * e];
  }
  // c^2 = (sum of V V C zeta^2 / 2) / total mass: must equal h^2 mu / M
  EXPECT_NEAR(stiff / mass, h * h * mu / M, 1e-10 * h * h * mu / M);
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 0) = 1.07;
  EXPECT_NEAR(homogeneous_energy(hom, F), homogeneous_energy(atoms, F), 1e-10 * homogeneous_energy(atoms, F));
}

TEST(homogenize_BadInput, WeightingNotNormalizedRegionWithoutNodesBadSpacing) {
  EXPECT_THROW(Weighting("table", {1, 1, 1}, 3, {0, 0.5, 1}, {1, 1, 1}), UsageError);  // integrates to 2
  EXPECT_NO_THROW(Weighting("table", {1, 1, 1}, 3, {0, 0.5, 1}, {0.5, 0.5, 0.5}));     // integrates to 1
  EXPECT_THROW(Weighting("parabola", {1, 1, 1}, 3), UsageError);
  const Body atoms = build_body(chain(16, 1.0, 1.0, 1.0));
  Weighting narrow("tophat", {0.1, 1, 1}, 1);  // no node within 0.1 of an atom
  HomogenizeOptions opt;
  opt.spacing = {0.5, 0, 0};
  opt.method = "direct";
  try {
    homogenize_body(atoms, narrow, opt);
    ADD_FAILURE() << "an averaging region without nodes was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("weighting.region"), std::string::npos) << e.what();
  }
  Weighting phi("tophat", {1, 1, 1}, 1);
  opt.method = "auto";
  opt.spacing = {0.3, 0, 0};  // does not divide the periodic box
  EXPECT_THROW(homogenize_body(atoms, phi, opt), UsageError);
}

TEST(homogenize_Fft, ConvolutionMatchesDirectSum) {
  const std::array<int, 3> n{6, 5, 4};
  const std::size_t N = 120;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> f(N), k(N);
  for (auto& v : f) v = u(rng);
  for (auto& v : k) v = u(rng);
  std::vector<double> ref(N, 0.0);
  auto idx = [&](int i, int j, int l) {
    return static_cast<std::size_t>(((i % 6 + 6) % 6) + 6 * (((j % 5 + 5) % 5) + 5 * ((l % 4 + 4) % 4)));
  };
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 5; ++j)
      for (int l = 0; l < 4; ++l)
        for (int a = 0; a < 6; ++a)
          for (int b = 0; b < 5; ++b)
            for (int c = 0; c < 4; ++c) ref[idx(i, j, l)] += k[idx(i - a, j - b, l - c)] * f[idx(a, b, c)];
  convolve_periodic(f, n, k);
  for (std::size_t I = 0; I < N; ++I) EXPECT_NEAR(f[I], ref[I], 1e-12 * 60);
}

// Non-periodic region: direct sums (auto picks them; fft is refused). Mass and the energy of
// homogeneous deformations are kept (1e-12 / 1e-10) although phi is cut at the ends: the
// per-atom normalization of the weights absorbs the truncation.
TEST(homogenize_Invariance, FiniteChainDirectSums) {
  AtomSet s;
  s.units = "lj";
  s.dimension = 1;
  s.box.len = {20, 1, 1};
  s.box.periodic = {false, false, false};
  for (int k = 0; k < 20; ++k) {
    s.mean.insert(s.mean.end(), {k + 0.5, 0.5, 0.5});
    s.mass.push_back(1.5);
    s.species.push_back(1);
  }
  s.covariance.assign(9 * 20, 0.0);
  s.potential = "style='harmonic'\nspring=2.0\nr0=0.9\n";  // prestressed springs: f0 != 0
  const Body atoms = build_body(s);
  EXPECT_EQ(atoms.nbonds(), 38u);
  Weighting phi("cosine", {1.6, 1, 1}, 1);
  HomogenizeOptions opt;
  opt.spacing = {0.5, 0, 0};
  HomogenizeReport rep;
  const Body hom = homogenize_body(atoms, phi, opt, &rep);
  EXPECT_EQ(rep.method, "direct");
  EXPECT_NEAR(hom.total_mass(), 30.0, 1e-12 * 30);
  for (double e : {0.97, 1.0, 1.04}) {
    Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
    F(0, 0) = e;
    const double Ua = homogeneous_energy(atoms, F);
    EXPECT_NEAR(homogeneous_energy(hom, F), Ua, 1e-10 * std::abs(Ua));
    const Eigen::Matrix3d H = F - Eigen::Matrix3d::Identity();
    EXPECT_NEAR(linear_homogeneous_energy(hom, H), linear_homogeneous_energy(atoms, H),
                1e-10 * std::abs(linear_homogeneous_energy(atoms, H)) + 1e-14);
  }
  opt.method = "fft";
  EXPECT_THROW(homogenize_body(atoms, phi, opt), UsageError);
}

// 2D: triangular Lennard-Jones lattice (dimension 2, volumes are areas): homogenization keeps
// mass, homogeneous energies and the in-plane elastic tensor (1e-10).
TEST(homogenize_Invariance, TriangularLattice2D) {
  const double a = 1.12, b = a * std::sqrt(3.0);
  const int nx = 6, ny = 4;
  AtomSet s;
  s.units = "lj";
  s.dimension = 2;
  s.box.len = {nx * a, ny * b, 1};
  s.box.periodic = {true, true, true};  // z is unused: no images along it
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (const auto& o : {std::array<double, 2>{0, 0}, std::array<double, 2>{0.5, 0.5}}) {
        s.mean.insert(s.mean.end(), {(i + o[0]) * a, (j + o[1]) * b, 0.5});
        s.mass.push_back(1.0);
        s.species.push_back(1);
      }
  s.covariance.assign(3 * s.mean.size(), 0.0);
  s.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  const Body atoms = build_body(s);
  EXPECT_EQ(atoms.nbonds() % atoms.nodes(), 0u);
  EXPECT_NEAR(atoms.volume[0], a * b / 2, 1e-14);
  Weighting phi("cubic_spline", {a, b / 2, 1}, 2);
  HomogenizeOptions opt;
  opt.spacing = {a / 2, b / 2, 0};
  const Body hom = homogenize_body(atoms, phi, opt);
  EXPECT_NEAR(hom.total_mass(), atoms.total_mass(), 1e-12 * atoms.total_mass());
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 0) = 1.03;
  F(0, 1) = 0.02;
  F(1, 1) = 0.98;
  const double U = homogeneous_energy(atoms, F);
  EXPECT_NEAR(homogeneous_energy(hom, F), U, 1e-10 * std::abs(U));
  const auto ca = elastic_tensor(atoms), ch = elastic_tensor(hom);
  EXPECT_LT((ca - ch).cwiseAbs().maxCoeff(), 1e-10 * ca.cwiseAbs().maxCoeff());
  // in-plane isotropy of the triangular lattice: c_1111 = c_2222 (1e-10)
  EXPECT_NEAR(ch(0, 0), ch(4, 4), 1e-10 * ch(0, 0));
}
