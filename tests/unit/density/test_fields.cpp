// Kernels, bond function and Hardy fields: normalization, uniformity, virial theorem vs LAMMPS,
// kinetic stress / temperature statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/density/fields.hpp"
#include "cg/density/kernel.hpp"
#include "cg/potential/neighbours.hpp"
#include "cg/potential/potential.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::density;

namespace {
const std::string kPot = "/usr/share/lammps/potentials/";

std::vector<Kernel> all_kernels(double R, const std::array<double, 3>& box) {
  std::vector<Kernel> k;
  for (const auto& info : registered_kernels()) {
    const KernelType t = kernel_type(info.name);
    std::array<double, 3> L{0, 0, 0};
    if (t == KernelType::cubic_cylinder || t == KernelType::quartic_cylinder) L = {box[2], 0, 0};
    if (t == KernelType::cubic_bar || t == KernelType::quartic_bar) L = {box[1], box[2], 0};
    if (t == KernelType::cell) L = {R, 0.8 * R, 0.9 * R};
    k.emplace_back(t, R, L, 0.0, 8);
  }
  return k;
}

// ∫_0^R g(r) dr with 64-point Gauss–Legendre on 16 panels (error << 1e-13 for these smooth profiles).
// Composite Simpson, 20000 panels, ending just inside the support (profile(1) is 0 by definition).
template <class G>
double integrate(G g, double a, double b) {
  b *= 1 - 1e-15;
  const int n = 20000;
  const double h = (b - a) / n;
  double s = g(a) + g(b);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * g(a + i * h);
  return s * h / 3;
}

// ∫ psi dV of the cell kernel from its point values: a midpoint sum over [-1.5 h, 1.5 h) per axis
// on cells of h/40 (their faces fall on the support's faces at ±h, so the sum of the piecewise
// constant kernel is exact up to round-off; a support or value off by one cell would change it
// by >= 1/80 per face).
double cell_integral(const Kernel& K) {
  const auto h = K.lengths();
  const int n = 120;
  double sum = 0;  // summed by rows and planes (round-off ~1e-14)
  for (int i = 0; i < n; ++i) {
    double plane = 0;
    for (int j = 0; j < n; ++j) {
      double row = 0;
      for (int k = 0; k < n; ++k)
        row += K(Eigen::Vector3d((-1.5 + (i + 0.5) / 40.0) * h[0], (-1.5 + (j + 0.5) / 40.0) * h[1],
                                 (-1.5 + (k + 0.5) / 40.0) * h[2]));
      plane += row;
    }
    sum += plane;
  }
  return sum * (h[0] / 40) * (h[1] / 40) * (h[2] / 40);
}

Box make_box(double lx, double ly, double lz, double xy, double xz, double yz) {
  Box b;
  b.len = {lx, ly, lz};
  b.xy = xy;
  b.xz = xz;
  b.yz = yz;
  return b;
}
}  // namespace

TEST(density_kernel, EachIntegratesToOne) {
  // Simpson with 20000 panels on polynomial/Gaussian profiles: error < 1e-12 (h^4 f''''/180).
  const double R = 1.7;
  for (const auto& K : all_kernels(R, {4, 5, 6})) {
    double I = 0;
    switch (K.type()) {
      case KernelType::cell:
        I = cell_integral(K);
        break;
      case KernelType::cubic_cylinder:
      case KernelType::quartic_cylinder:
        I = 2 * std::numbers::pi * K.lengths()[0] * integrate([&](double r) { return K.profile(r / R) * r; }, 0, R);
        break;
      case KernelType::cubic_bar:
      case KernelType::quartic_bar:
        I = 2 * K.lengths()[0] * K.lengths()[1] * integrate([&](double x) { return K.profile(x / R); }, 0, R);
        break;
      default:
        I = 4 * std::numbers::pi * integrate([&](double r) { return K.profile(r / R) * r * r; }, 0, R);
    }
    EXPECT_NEAR(I, 1.0, 1e-12) << K.name();
    EXPECT_GE(K(Eigen::Vector3d(0.1, 0.2, 0.3)), 0.0);
    EXPECT_EQ(K(Eigen::Vector3d(2 * R, 0, 0)), 0.0) << K.name();
  }
}

TEST(density_kernel, BondFunctionExactAndQuadrature) {
  const double R = 1.3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (const auto& K : all_kernels(R, {4, 4, 4})) {
    const Kernel fine(K.type(), R, K.lengths(), K.sigma(), 64);
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d y(u(rng), u(rng), u(rng)), d(u(rng), u(rng), u(rng));
      // zero-length bond: B = psi(y)
      EXPECT_NEAR(K.bond(y, Eigen::Vector3d::Zero()), K(y), 1e-15 * (1 + K(y)));
      // against a 200000-point midpoint rule (error ~1e-9 relative for the discontinuous step/cell).
      double ref = 0;
      const int n = 200000;
      for (int i = 0; i < n; ++i) ref += K(y - (i + 0.5) / n * d);
      ref /= n;
      // midpoint error: <= 1/(V n) per support boundary crossed (step/cell); smooth kernels with a
      // kink (|s|^3 terms) converge as Gauss–Legendre on a non-smooth integrand: 1e-4 relative.
      const double tol = K.exact_bond() ? 6.0 / (K.volume() * n) : 1e-4 * std::abs(ref) + 1e-12;
      EXPECT_NEAR(K.bond(y, d), ref, tol) << K.name();
      if (!K.exact_bond()) {
        EXPECT_NEAR(K.bond(y, d), fine.bond(y, d), 1e-4 * std::abs(fine.bond(y, d)) + 1e-12) << K.name();
      }
    }
  }
  // quartic sphere: integrand is a degree-4 polynomial in λ, 3-point Gauss–Legendre is exact.
  const Kernel q3(KernelType::quartic_sphere, R, {0, 0, 0}, 0, 3), q40(KernelType::quartic_sphere, R, {0, 0, 0}, 0, 40);
  const Eigen::Vector3d y(0.3, -0.2, 0.5), d(1.1, 0.4, -0.9);
  EXPECT_NEAR(q3.bond(y, d), q40.bond(y, d), 1e-14 * q40.bond(y, d));
}

TEST(density_fields, TotalMassIsExactOnGridForEveryKernel) {
  // Grid normalization makes sum_g rho_g dV = sum m exactly; 1e-12 relative allows round-off.
  std::mt19937 rng(11);
  for (bool tri : {false, true}) {
    const Box b = tri ? make_box(8, 7, 9, 1.5, -1.0, 0.8) : make_box(8, 7, 9, 0, 0, 0);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> x, m;
    for (int i = 0; i < 200; ++i) {
      const Eigen::Vector3d p =
          b.from_fractional(Eigen::Vector3d(u(rng), u(rng), u(rng)) * 1.3 - Eigen::Vector3d::Constant(0.15));
      x.insert(x.end(), {p[0], p[1], p[2]});
      m.push_back(1 + u(rng));
    }
    std::vector<std::int32_t> sp(200, 1);
    double M = 0;
    for (double v : m) M += v;
    for (const auto& K : all_kernels(2.0, {8, 7, 9})) {
      Sampling s;
      s.shape = {16, 14, 18};
      FieldComputer fc(K, s, nullptr, cg::units("lj"));
      FrameInput in{&b, &x, nullptr, &m, &sp};
      const auto raw = fc.raw(in);
      double tot = 0;
      for (std::size_t g = 0; g < s.size(); ++g) tot += raw[g];
      tot *= b.volume() / static_cast<double>(s.size());
      EXPECT_NEAR(tot, M, 1e-12 * M) << K.name() << (tri ? " triclinic" : "");
      // Analytic normalization: a quadrature of the kernel, close but not exact.
      FieldComputer fa(K, s, nullptr, cg::units("lj"), Normalization::analytic);
      const auto ra = fa.raw(in);
      double ta = 0;
      for (std::size_t g = 0; g < s.size(); ++g) ta += ra[g];
      ta *= b.volume() / static_cast<double>(s.size());
      EXPECT_NEAR(ta, M, (K.exact_bond() ? 0.1 : 0.02) * M) << K.name();
    }
  }
}

TEST(density_fields, PerfectLatticeGivesUniformDensity) {
  // fcc, a = 1, 6x6x6 cells, quartic sphere R = 2.5 a: at every grid point the (analytic) density
  // equals the lattice density 4/a^3 to a few 1e-3 (the lattice sum of a C1 kernel); deviations
  // shrink with R (checked: R = 1.5 a is worse).
  const int n = 6;
  std::vector<double> x, m;
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (auto& bb : basis) {
          x.insert(x.end(), {i + bb[0] + 0.1, j + bb[1] + 0.1, k + bb[2] + 0.1});
          m.push_back(1.0);
        }
  std::vector<std::int32_t> sp(m.size(), 1);
  const Box b = make_box(n, n, n, 0, 0, 0);
  auto spread = [&](double R) {
    Sampling s;
    s.shape = {10, 10, 10};
    FieldComputer fc(Kernel(KernelType::quartic_sphere, R), s, nullptr, cg::units("lj"), Normalization::analytic);
    FrameInput in{&b, &x, nullptr, &m, &sp};
    const auto raw = fc.raw(in);
    double worst = 0;
    for (std::size_t g = 0; g < s.size(); ++g) worst = std::max(worst, std::abs(raw[g] - 4.0) / 4.0);
    return worst;
  };
  const double w25 = spread(2.5), w15 = spread(1.5);
  std::printf("perfect lattice, max |rho/rho0 - 1|: R=1.5a %.3e  R=2.5a %.3e\n", w15, w25);
  EXPECT_LT(w25, 5e-3);
  EXPECT_LT(w25, w15);
}

namespace {
struct Strained {
  cg::testing::LammpsRef ref;
  std::string toml, units;
};
Strained strained(bool eam, bool tri) {
  Strained s;
  std::vector<std::string> c;
  if (eam) {
    s.units = "metal";
    c = {"units metal",
         "atom_style atomic",
         "boundary p p p",
         "lattice fcc 3.615",
         "region box prism 0 4 0 4 0 4 0 0 0 units lattice",
         "create_box 1 box",
         "create_atoms 1 box",
         "mass 1 63.55",
         "pair_style eam",
         "pair_coeff * * " + kPot + "Cu_u3.eam"};
    s.toml = "style='eam'\nfile='" + kPot + "Cu_u3.eam'\n";
  } else {
    s.units = "lj";
    c = {"units lj",
         "atom_style atomic",
         "boundary p p p",
         "lattice fcc 1.0",
         "region box prism 0 4 0 4 0 4 0 0 0 units lattice",
         "create_box 1 box",
         "create_atoms 1 box",
         "mass 1 1.0",
         "pair_style lj/cut 2.5",
         "pair_coeff * * 1.0 1.0"};
    s.toml = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  }
  c.push_back("change_box all x scale 1.02 y scale 0.985 z scale 1.01 remap units box");
  if (tri) c.push_back("change_box all xy final 0.3 xz final -0.2 yz final 0.25 remap units lattice");
  s.ref = cg::testing::run_lammps(c);
  return s;
}
}  // namespace

class density_virial : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(density_virial, HardyStressEqualsLammpsPressure) {
  const auto [eam, tri] = GetParam();
  const Strained S = strained(eam, tri);
  auto pot = potential::make_potential_from_toml(S.toml, "test");
  const auto& u = cg::units(S.units);
  const Box& b = S.ref.box;
  std::vector<double> m(S.ref.natoms(), 1.0);
  FrameInput in{&b, &S.ref.x, nullptr, &m, &S.ref.type};
  const int ij[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  const double pscale = std::max({std::abs(S.ref.p[0]), std::abs(S.ref.p[1]), std::abs(S.ref.p[2])});
  ASSERT_GT(pscale, 0);
  (void)ij;
  // (a) a cell kernel spanning the periodic box, evaluated at one point: exact (1e-8 relative).
  {
    Sampling s;
    s.points = {b.from_fractional(Eigen::Vector3d(0.31, 0.52, 0.77))};
    Kernel K(KernelType::cell, 0, {b.len[0] / 2, b.len[1] / 2, b.len[2] / 2});
    FieldComputer fc(K, s, pot.get(), u);
    const auto f = fc.derive(fc.raw(in));
    for (int c = 0; c < 6; ++c) EXPECT_NEAR(f[10 + c], -S.ref.p[c], 1e-8 * pscale) << "cell point, component " << c;
  }
  // (b) box average of the grid field, every kernel (grid normalization makes it exact).
  const double R = 0.45 * std::min({b.len[0], b.len[1], b.len[2]}) * (tri ? 0.85 : 1.0);
  for (const auto& K : all_kernels(R, b.len)) {
    Sampling s;
    s.shape = {9, 9, 9};
    Kernel KK = K;
    if (K.type() == KernelType::cell) KK = Kernel(KernelType::cell, 0, {b.len[0] / 3, b.len[1] / 4, b.len[2] / 3.5});
    FieldComputer fc(KK, s, pot.get(), u);
    const auto f = fc.derive(fc.raw(in));
    const int C = FieldComputer::total_components();
    for (int c = 0; c < 6; ++c) {
      double avg = 0;
      for (std::size_t g = 0; g < s.size(); ++g) avg += f[g * C + 10 + c];
      avg /= static_cast<double>(s.size());
      EXPECT_NEAR(avg, -S.ref.p[c], 1e-8 * pscale) << KK.name() << " component " << c;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(LjEam, density_virial,
                         ::testing::Combine(::testing::Values(false, true), ::testing::Values(false, true)));

TEST(density_fields, SpherePointValuesApproachVirialAsRGrows) {
  // Lattice a = 3.615, 6x6x6 cells: the interior Hardy stress of a sphere kernel at a point
  // converges to the virial stress as R/a grows (surface error ~ a/R).
  std::vector<std::string> c = {"units metal",
                                "atom_style atomic",
                                "boundary p p p",
                                "lattice fcc 3.615",
                                "region box block 0 6 0 6 0 6 units lattice",
                                "create_box 1 box",
                                "create_atoms 1 box",
                                "mass 1 63.55",
                                "pair_style eam",
                                "pair_coeff * * " + kPot + "Cu_u3.eam",
                                "change_box all x scale 1.02 y scale 0.99 remap units box"};
  const auto ref = cg::testing::run_lammps(c);
  auto pot = potential::make_potential_from_toml("style='eam'\nfile='" + kPot + "Cu_u3.eam'\n", "t");
  std::vector<double> m(ref.natoms(), 63.55);
  FrameInput in{&ref.box, &ref.x, nullptr, &m, &ref.type};
  const double a = 3.615;
  double prev = 1e300, last = 0;
  std::printf("R/a  rel.err(sigma_xx)  [quartic_sphere, point at (0.37,0.41,0.43) of the box]\n");
  for (double Ra : {1.0, 1.5, 2.0, 2.9}) {
    Sampling s;
    s.points = {ref.box.from_fractional(Eigen::Vector3d(0.37, 0.41, 0.43))};
    FieldComputer fc(Kernel(KernelType::quartic_sphere, Ra * a * 1.0), s, pot.get(), cg::units("metal"));
    const auto f = fc.derive(fc.raw(in));
    const double err = std::abs(f[10] + ref.p[0]) / std::abs(ref.p[0]);
    std::printf("%4.1f  %.3e\n", Ra, err);
    last = err;
    if (Ra >= 2.0) {
      EXPECT_LT(err, prev * 1.5);
    }
    prev = err;
  }
  EXPECT_LT(last, 0.05);
}

TEST(density_fields, MaxwellBoltzmannKineticStressAndTemperature) {
  // Seeded MB velocities at T = 1.3 (lj), N = 4000 atoms, masses 1 and 2, one cell kernel covering
  // the box: E[T_est] = T (1 - sum m^2... ) exactly for the local-mean-removed estimator; the test
  // compares with 4 standard errors (std error of T ~ T sqrt(2/(3N))).
  const int N = 4000;
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0, 10);
  std::vector<double> x, v, m;
  const double T = 1.3;
  for (int i = 0; i < N; ++i) {
    const double mi = i % 2 ? 2.0 : 1.0;
    std::normal_distribution<double> g(0, std::sqrt(T / mi));
    x.insert(x.end(), {u(rng), u(rng), u(rng)});
    v.insert(v.end(), {g(rng) + 0.5, g(rng) - 0.2, g(rng)});  // plus a streaming velocity
    m.push_back(mi);
  }
  std::vector<std::int32_t> sp(N, 1);
  const Box b = make_box(10, 10, 10, 0, 0, 0);
  Sampling s;
  s.points = {Eigen::Vector3d(5, 5, 5)};
  FieldComputer fc(Kernel(KernelType::cell, 0, {5, 5, 5}), s, nullptr, cg::units("lj"));
  FrameInput in{&b, &x, &v, &m, &sp};
  const auto f = fc.derive(fc.raw(in));
  // mass-weighted mean removal loses 3 of 3N degrees of freedom: E[T_est] = T (N - 1)/N.
  const double expect_T = T * (N - 1.0) / N, se_T = T * std::sqrt(2.0 / (3.0 * N));
  EXPECT_NEAR(f[28], expect_T, 4 * se_T);
  const double n = N / b.volume();
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[16 + c], -n * expect_T, 4 * n * T * std::sqrt(2.0 / N));
  for (int c = 3; c < 6; ++c) EXPECT_NEAR(f[16 + c], 0.0, 4 * n * T * std::sqrt(1.0 / N));
  EXPECT_NEAR(f[5], 0.5, 4 * std::sqrt(T / 1.5 / N));  // streaming velocity recovered
}

TEST(density_fields, KernelLargerThanHalfBoxIsRefused) {
  const Box b = make_box(10, 10, 10, 0, 0, 0);
  Kernel K(KernelType::quartic_sphere, 5.5);
  EXPECT_THROW(K.check_fits(b.h(), b.periodic, "kernel.radius"), UsageError);
  Kernel ok(KernelType::quartic_sphere, 5.0);
  EXPECT_NO_THROW(ok.check_fits(b.h(), b.periodic, "kernel.radius"));
}

TEST(density_fields, StretchedHarmonicChainStressIsAnalytic) {
  // Periodic chain, spacing h > r0: each of the N springs carries tension mu (h - r0), so the
  // box-average stress is sigma_xx = N mu (h - r0) h / V exactly (1e-12), other components 0.
  const int N = 20;
  const double h = 1.1, r0 = 1.0, mu = 2.0;
  auto pot = potential::make_potential_from_toml("style='harmonic'\nspring=2.0\nr0=1.0\n", "t");
  std::vector<double> x, m(N, 1.0);
  for (int i = 0; i < N; ++i) x.insert(x.end(), {(i + 0.5) * h, 0.0, 0.0});
  std::vector<std::int32_t> sp(N, 1);
  const Box b = make_box(N * h, 2.0, 2.0, 0, 0, 0);
  const double expect = N * mu * (h - r0) * h / b.volume();
  for (KernelType t : {KernelType::quartic_bar, KernelType::cubic_bar, KernelType::cell}) {
    Sampling s;
    s.shape = {40, 1, 1};
    Kernel K = t == KernelType::cell ? Kernel(t, 0, {2.2, 1.0, 1.0}) : Kernel(t, 3.0, {2.0, 2.0, 0});
    FieldComputer fc(K, s, pot.get(), cg::units("lj"));
    FrameInput in{&b, &x, nullptr, &m, &sp};
    const auto f = fc.derive(fc.raw(in));
    const int C = FieldComputer::total_components();
    double avg = 0, off = 0;
    for (std::size_t g = 0; g < s.size(); ++g) {
      avg += f[g * C + 10];
      off = std::max(off, std::abs(f[g * C + 11]) + std::abs(f[g * C + 13]));
    }
    EXPECT_NEAR(avg / static_cast<double>(s.size()), expect, 1e-12 * expect) << K.name();
    EXPECT_LT(off, 1e-14);
    // uniform chain: the bar-kernel stress is the same at every grid point (interior = everywhere)
    for (std::size_t g = 0; g < s.size(); ++g)
      EXPECT_NEAR(f[g * C + 10], expect, 1e-9 * expect) << K.name() << " " << g;
  }
}

TEST(density_fields, OrthogonalFastPathMatchesGeneralPath) {
  // The row-wise stamping used for orthogonal periodic boxes must give the general (triclinic)
  // path's values: a tilt of 1e-300 selects the general path without changing the geometry.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-2, 12);
  std::vector<double> x, v, m;
  for (int i = 0; i < 300; ++i) {
    x.insert(x.end(), {u(rng), u(rng), u(rng)});
    v.insert(v.end(), {u(rng), u(rng), u(rng)});
    m.push_back(1 + 0.01 * i);
  }
  std::vector<std::int32_t> sp(300, 1);
  // Also the cell kernel (interval and histogram paths) and a non-periodic z (clipped stamps).
  std::vector<Kernel> kernels;
  for (KernelType t : {KernelType::step, KernelType::cubic_sphere, KernelType::quartic_sphere, KernelType::gaussian})
    kernels.emplace_back(t, 2.3);
  kernels.emplace_back(KernelType::cell, 0, std::array<double, 3>{1.1, 0.9, 1.3});
  kernels.emplace_back(KernelType::cell, 0, std::array<double, 3>{5.0 / 13, 4.5 / 11, 5.5 / 12});  // histogram
  for (const bool zper : {true, false}) {
    Box bo = make_box(10, 9, 11, 0, 0, 0), bt = make_box(10, 9, 11, 1e-300, 0, 0);
    bo.periodic[2] = bt.periodic[2] = zper;
    ASSERT_TRUE(bt.triclinic());
    for (const Kernel& K : kernels) {
      Sampling s;
      s.shape = {13, 11, 12};
      for (int threads : {1, 2})
        for (const bool with_v : {true, false}) {  // without velocities: mass and number only (own fast paths)
          FieldComputer fc(K, s, nullptr, cg::units("lj"), Normalization::grid, threads);
          const std::vector<double>* vp = with_v ? &v : nullptr;
          FrameInput io{&bo, &x, vp, &m, &sp}, it{&bt, &x, vp, &m, &sp};
          const auto ro = fc.raw(io), rt = fc.raw(it);
          double scale = 0;
          for (double a : rt) scale = std::max(scale, std::abs(a));
          for (std::size_t i = 0; i < ro.size(); ++i)
            ASSERT_NEAR(ro[i], rt[i], 1e-12 * scale)
                << K.name() << " z periodic " << zper << " threads " << threads << " velocities " << with_v << " " << i;
        }
    }
  }
}

TEST(density_fields, NonPeriodicDirectionConservesMassAwayFromTheWalls) {
  // z not periodic: atoms at least R from the z walls keep all their mass on the grid (1e-12);
  // the neighbour list and the stress use no z images (LJ pair across the z "wall" absent).
  Box b = make_box(6, 6, 12, 0, 0, 0);
  b.periodic = {true, true, false};
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> x, m;
  for (int i = 0; i < 100; ++i) {
    x.insert(x.end(), {6 * u(rng), 6 * u(rng), 2.5 + 7 * u(rng)});
    m.push_back(2.0);
  }
  std::vector<std::int32_t> sp(100, 1);
  for (KernelType t : {KernelType::quartic_sphere, KernelType::cubic_sphere, KernelType::step}) {
    Sampling s;
    s.shape = {12, 12, 24};
    FieldComputer fc(Kernel(t, 2.0), s, nullptr, cg::units("lj"));
    FrameInput in{&b, &x, nullptr, &m, &sp};
    const auto raw = fc.raw(in);
    double tot = 0;
    for (std::size_t g = 0; g < s.size(); ++g) tot += raw[g];
    EXPECT_NEAR(tot * b.volume() / static_cast<double>(s.size()), 200.0, 1e-12 * 200) << kernel_name(t);
  }
  // two atoms 1.1 apart across z = 0 / z = 12 interact only when z is periodic
  std::vector<double> x2 = {3, 3, 0.3, 3, 3, 11.5};
  auto pot = potential::make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n", "t");
  EXPECT_EQ(potential::build_neighbours(b, x2, 2.5).size(), 0u);
  Box bp = b;
  bp.periodic = {true, true, true};
  EXPECT_EQ(potential::build_neighbours(bp, x2, 2.5).size(), 1u);
}

TEST(density_fields, CellKernelOfTheGridSpacingIsTheHistogram) {
  // A cell kernel whose half widths are half the grid spacing puts each atom on exactly one grid
  // point: rho_g = (sum of the masses in bin g) / dV, n_g = count_g / dV, with the bin of an atom
  // floor(s n) of its wrapped fractional coordinate (histogramdd; on a face see below). Counted
  // here independently.
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-5, 15);
  const std::array<int, 3> n{7, 9, 8};
  const Box b = make_box(10, 9, 11, 0, 0, 0);
  std::vector<double> x, m;
  for (int i = 0; i < 2000; ++i) {
    x.insert(x.end(), {u(rng), u(rng), u(rng)});
    m.push_back(1 + 0.01 * (i % 7));
  }
  // far periodic images (more than 5 boxes out) and atoms on bin faces take the general path
  x.insert(x.end(), {57.3, -48.1, 101.0, 0.0, 0.0, 0.0, -10.0, 9.0, 0.0});
  m.insert(m.end(), {1.5, 1.25, 1.75});
  std::vector<std::int32_t> sp(m.size(), 1);
  const std::size_t G = static_cast<std::size_t>(n[0]) * n[1] * n[2];
  std::vector<double> mass_hist(G, 0.0), count(G, 0.0);
  for (std::size_t a = 0; a < m.size(); ++a) {
    std::size_t g = 0;
    for (int k = 0; k < 3; ++k) {
      double s = x[3 * a + k] / b.len[k];
      s -= std::floor(s);
      // The cell kernel is half open, grid point minus atom in [-L, L): an atom exactly on a bin
      // face belongs to the lower bin, ceil(s n) - 1 (floor(s n) everywhere else).
      const long bin = static_cast<long>(std::ceil(s * n[k])) - 1;
      g = g * static_cast<std::size_t>(n[k]) + static_cast<std::size_t>(bin < 0 ? bin + n[k] : bin);
    }
    mass_hist[g] += m[a];
    count[g] += 1;
  }
  const double dV = b.volume() / static_cast<double>(G);
  Sampling s;
  s.shape = n;
  for (int threads : {1, 2}) {
    FieldComputer fc(Kernel(KernelType::cell, 0, {5.0 / n[0], 4.5 / n[1], 5.5 / n[2]}), s, nullptr, cg::units("lj"),
                     Normalization::grid, threads);
    FrameInput in{&b, &x, nullptr, &m, &sp};
    Counters c;
    const auto raw = fc.raw(in, &c);
    EXPECT_EQ(c.atom_stamps, m.size());  // one grid point per atom
    for (std::size_t g = 0; g < G; ++g) {
      ASSERT_NEAR(raw[g] * dV, mass_hist[g], 1e-12 * (1 + mass_hist[g])) << g;
      ASSERT_NEAR(raw[G + g] * dV, count[g], 1e-12 * (1 + count[g])) << g;
    }
  }
}

TEST(density_fields, PointsWithCellListsEqualBruteForceAndTheGrid) {
  // Explicit points use cell lists; their fields must equal (a) a brute-force sum over all atoms
  // and periodic images computed here with Kernel::operator(), (b) the grid path with analytic
  // normalization at points placed on the grid (atom and bond stamps), orthogonal, triclinic and
  // with a non-periodic direction.
  auto pot = potential::make_potential_from_toml("style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n", "t");
  std::mt19937 rng(23);
  for (int variant = 0; variant < 3; ++variant) {
    Box b = variant == 1 ? make_box(8, 7.5, 9, 1.2, -0.8, 0.6) : make_box(8, 7.5, 9, 0, 0, 0);
    if (variant == 2) b.periodic = {true, false, true};
    // jittered simple cubic lattice (no overlapping atoms)
    std::normal_distribution<double> g(0, 0.05), gv(0, 0.5);
    std::vector<double> x, v, m;
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 6; ++j)
        for (int k = 0; k < 8; ++k) {
          const Eigen::Vector3d p = b.from_fractional(Eigen::Vector3d((i + 0.3) / 7, (j + 0.4) / 6, (k + 0.5) / 8));
          x.insert(x.end(), {p[0] + g(rng), p[1] + g(rng), p[2] + g(rng)});
          v.insert(v.end(), {gv(rng), gv(rng), gv(rng)});
          m.push_back(1.0 + 0.1 * (k % 3));
        }
    std::vector<std::int32_t> sp(m.size(), 1);
    const Kernel K(KernelType::quartic_sphere, 1.7);
    Sampling grid;
    grid.shape = {6, 5, 7};
    Sampling pts;
    for (std::size_t p = 0; p < grid.size(); ++p) pts.points.push_back(grid.position(p, b));
    FrameInput in{&b, &x, &v, &m, &sp};
    FieldComputer fg(K, grid, pot.get(), cg::units("lj"), Normalization::analytic, 2);
    FieldComputer fp(K, pts, pot.get(), cg::units("lj"), Normalization::analytic, 2);
    const auto rg = fg.raw(in), rp = fp.raw(in);
    const std::size_t P = pts.size();
    ASSERT_EQ(rg.size(), rp.size());
    double scale = 0;
    for (double a : rg) scale = std::max(scale, std::abs(a));
    for (std::size_t i = 0; i < rg.size(); ++i) ASSERT_NEAR(rp[i], rg[i], 1e-12 * scale) << variant << " " << i;
    // brute force, mass and number channels
    const Eigen::Matrix3d H = b.h(), Hi = H.inverse();
    for (std::size_t p = 0; p < P; ++p) {
      double rho = 0, num = 0;
      for (std::size_t a = 0; a < m.size(); ++a) {
        const Eigen::Vector3d ds = Hi * (pts.points[p] - Eigen::Vector3d(x[3 * a], x[3 * a + 1], x[3 * a + 2]));
        for (int i = -2; i <= 2; ++i)
          for (int j = -2; j <= 2; ++j)
            for (int k = -2; k <= 2; ++k) {
              const std::array<int, 3> img{i, j, k};
              bool skip = false;
              for (int c = 0; c < 3; ++c) skip |= !b.periodic[c] && img[c] != 0;
              if (skip) continue;
              const double w = K(H * (ds - Eigen::Vector3d(i, j, k)));
              rho += m[a] * w;
              num += w;
            }
      }
      ASSERT_NEAR(rp[p], rho, 1e-12 * (1 + rho)) << variant << " " << p;
      ASSERT_NEAR(rp[P + p], num, 1e-12 * (1 + num)) << variant << " " << p;
    }
  }
}

TEST(density_fields, PointMajorAccumulatorsHoldTheRawChannels) {
  // accumulate() (point-major, only the channels the input needs) and raw() (channel-major, 18)
  // carry the same numbers; repeated accumulate() calls sum frames.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 9);
  std::vector<double> x, v, m;
  for (int i = 0; i < 200; ++i) {
    x.insert(x.end(), {u(rng), u(rng), u(rng)});
    v.insert(v.end(), {u(rng) - 4.5, u(rng) - 4.5, u(rng) - 4.5});
    m.push_back(2.0);
  }
  std::vector<std::int32_t> sp(200, 1);
  const Box b = make_box(9, 9, 9, 0, 0, 0);
  Sampling s;
  s.shape = {9, 10, 11};
  FieldComputer fc(Kernel(KernelType::quartic_sphere, 2.0), s, nullptr, cg::units("lj"));
  const std::vector<double>* none = nullptr;
  for (const std::vector<double>* vel : {none, static_cast<const std::vector<double>*>(&v)}) {
    FrameInput in{&b, &x, vel, &m, &sp};
    const int nch = fc.raw_channels(in);
    EXPECT_EQ(nch, vel ? 12 : 2);
    const auto raw = fc.raw(in);
    std::vector<double> acc;
    fc.accumulate(in, acc);
    fc.accumulate(in, acc);
    const std::size_t G = s.size();
    ASSERT_EQ(acc.size(), G * nch);
    for (std::size_t p = 0; p < G; ++p)
      for (int ch = 0; ch < kRaw; ++ch) {
        const double want = ch < nch ? 2 * raw[ch * G + p] : 0.0;
        if (ch < nch)
          ASSERT_NEAR(acc[p * nch + ch], want, 1e-13 * (1 + std::abs(want))) << p << " " << ch;
        else
          ASSERT_EQ(raw[ch * G + p], 0.0);
      }
  }
}
