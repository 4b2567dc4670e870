// PD dispersion (cg::dispersion): the closed forms against fine 1D bodies (Bloch analysis of
// the bonds) with the discretization error bounded, the matched-parameter values, Cin against
// quadrature, 3D PMB against a direct integral, and homogenized / rescaled chain bodies.
#include <gsl/gsl_integration.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/dispersion/lattice_dynamics.hpp"
#include "cg/dispersion/pd_analytic.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/rescale/rescale.hpp"

using namespace cg;
using namespace cg::dispersion;
using V3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;

namespace {

// A 1D body with one node per period h (volume h, density rho) and bonds to every node at
// |xi| = j h <= cut, micromodulus C(|xi|) with trapezoid weights (1/2 on the last bond when
// `half_last`): rho omega^2 = sum_j h w_j C(jh) (1 - cos kappa j h) = 2 x trapezoid of
// int_0^cut C (1 - cos kappa xi) dxi.
body::Body line_body(double h, int n, double rho, const std::function<double(double)>& C, bool half_last) {
  body::Body b;
  b.units = "lj";
  b.dimension = 1;
  b.kind = "homogenized";
  b.box.len = {h, 1, 1};
  b.box.periodic = {true, false, false};
  b.horizon = n * h;
  b.x = {0, 0.5, 0.5};
  b.volume = {h};
  b.mass = {rho * h};
  b.species = {1};
  b.offsets = {0, 2 * static_cast<std::int64_t>(n)};
  for (int j = 1; j <= n; ++j)
    for (int s : {-1, 1}) {
      b.partner.push_back(0);
      b.zeta.insert(b.zeta.end(), {s * j * h, 0, 0});
      b.f0.insert(b.f0.end(), {0, 0, 0});
      std::array<double, 9> c{};
      c[0] = C(j * h) * (half_last && j == n ? 0.5 : 1.0);
      b.C.insert(b.C.end(), c.begin(), c.end());
      b.family_of_bond.push_back(-1);
    }
  return b;
}

std::vector<KPoint> chain_points(double a, int n) {
  PathSpec ps;
  ps.lattice = "chain";
  ps.a = a;
  return BrillouinPath(ps).sample(n);
}

// Composite 24-point Gauss-Legendre on pieces of length <= 0.25 (GSL's nodes): machine
// precision for these smooth integrands (a polynomial of degree 47 per piece is exact).
double integrate(const std::function<double(double)>& f, double a, double b) {
  static gsl_integration_glfixed_table* t = gsl_integration_glfixed_table_alloc(24);
  const int pieces = std::max(1, static_cast<int>(std::ceil((b - a) / 0.25)));
  double s = 0;
  for (int i = 0; i < pieces; ++i) {
    const double lo = a + (b - a) * i / pieces, hi = a + (b - a) * (i + 1) / pieces;
    for (std::size_t k = 0; k < 24; ++k) {
      double x = 0, w = 0;
      gsl_integration_glfixed_point(lo, hi, k, &x, &w, t);
      s += w * f(x);
    }
  }
  return s;
}
}  // namespace

// The 1D closed forms against the Bloch analysis of fine 1D bodies (40000 bonds per side).
// The body's sum is twice the trapezoid rule of int_0^delta C (1 - cos kappa xi) dxi; by
// Euler-Maclaurin its error is (h^2/6)(g'(delta) - g'(0)) + O(h^4), g = C (1 - cos kappa xi):
// subtracting that term the sum equals the closed form to 3e-11 (the O(h^4) rest is ~1e-17;
// what is left is the round-off of 80000-term sums that form 1 - cos by cancellation, so
// kappa >= 0.3), and without it the closed form and the body agree to 1e-8 in omega^2 (and in
// omega), within the bound.
// Gaussian: unbounded support cut at 12 l (tail e^-144) and the trapezoid rule of a smooth
// decaying function is spectrally accurate: 3e-11 directly.
TEST(dispersion_ClosedForm, OneDimensionalAgainstFineBodies) {
  const double rho = 1.7, E = 2.3, delta = 1.9, l = 0.8;
  const int n = 40000;
  for (const std::string kind : {"constant", "pmb", "gaussian"}) {
    ClosedForm cf;
    cf.micromodulus = kind;
    cf.modulus = E;
    cf.density = rho;
    cf.horizon = delta;
    cf.length = l;
    std::function<double(double)> C;
    double cut = delta;
    if (kind == "constant") C = [&](double) { return 3 * E / (delta * delta * delta); };
    if (kind == "pmb") C = [&](double x) { return 2 * E / (delta * delta) / x; };
    if (kind == "gaussian") {
      C = [&](double x) { return 4 * E / (l * l * l * std::sqrt(kPi)) * std::exp(-x * x / (l * l)); };
      cut = 12 * l;
    }
    const double h = cut / n;
    const body::Body b = line_body(h, n, rho, C, kind != "gaussian");
    const ForceConstants fc = body_force_constants(b, BodyLatticeOptions{});
    double worst_direct = 0, worst_corrected = 0, worst_bound = 0;
    for (double kap : {0.3, 0.7, 1.9, 4.2, 11.0}) {
      const double exact = closed_form_omega2(cf, kap)[0];
      Eigen::VectorXd w;
      Eigen::MatrixXcd e;
      eigen_modes(dynamical_matrix(fc, V3(kap, 0, 0)), w, e);
      const double body_w2 = w[0] * w[0];
      double em = 0;  // (h^2/6)(g'(cut) - g'(0))
      if (kind != "gaussian") {
        const double c0 = C(delta) * delta;  // pmb: c; constant: C0 delta
        if (kind == "constant")
          em = h * h / 6 * (C(delta) * kap * std::sin(kap * delta)) / rho;
        else
          em = h * h / 6 * c0 *
               ((kap * std::sin(kap * delta) / delta - (1 - std::cos(kap * delta)) / (delta * delta)) - kap * kap / 2) /
               rho;
      }
      worst_direct = std::max(worst_direct, std::abs(body_w2 - exact) / exact);
      worst_corrected = std::max(worst_corrected, std::abs(body_w2 - em - exact) / exact);
      worst_bound = std::max(worst_bound, std::abs(em) / exact);
      EXPECT_LE(std::abs(body_w2 - exact), 1.01 * std::abs(em) + 3e-11 * exact) << kind << " kappa " << kap;
      EXPECT_NEAR(std::sqrt(body_w2), std::sqrt(exact), 1e-8 * std::sqrt(exact)) << kind << " kappa " << kap;
    }
    std::printf("%-8s |body - closed| / closed <= %.2e (Euler-Maclaurin bound %.2e), corrected %.2e\n", kind.c_str(),
                worst_direct, worst_bound, worst_corrected);
    EXPECT_LT(worst_corrected, 3e-11) << kind;
    EXPECT_LT(worst_bound, 1e-8) << kind;
  }
}

// Fourth-order matched parameters (h = mu = M = 1: E = 1, rho = 1): omega at kappa h = pi/2 is
// 1.414214 (chain), 1.416687 (constant, delta = sqrt(5/3)), 1.418512 (PMB, delta = sqrt(2)),
// 1.422325 (Gaussian, l = sqrt(2/3)); to the 7 digits quoted (5e-7).
TEST(dispersion_ClosedForm, MatchedParametersValues) {
  ClosedForm cf;
  cf.modulus = 1;
  cf.density = 1;
  const double k = kPi / 2;
  cf.micromodulus = "constant";
  cf.horizon = std::sqrt(5.0 / 3.0);
  EXPECT_NEAR(std::sqrt(closed_form_omega2(cf, k)[0]), 1.416687, 5e-7);
  cf.micromodulus = "pmb";
  cf.horizon = std::sqrt(2.0);
  EXPECT_NEAR(std::sqrt(closed_form_omega2(cf, k)[0]), 1.418512, 5e-7);
  cf.micromodulus = "gaussian";
  cf.length = std::sqrt(2.0 / 3.0);
  EXPECT_NEAR(std::sqrt(closed_form_omega2(cf, k)[0]), 1.422325, 5e-7);
  // long waves: omega^2 -> E kappa^2 / rho for every micromodulus (1e-6 at kappa delta = 1e-3)
  for (const std::string m : {"constant", "pmb", "gaussian"}) {
    cf.micromodulus = m;
    EXPECT_NEAR(closed_form_omega2(cf, 1e-3)[0], 1e-6, 1e-12) << m;
  }
  cf.density = -1;
  EXPECT_THROW(validate(cf), UsageError);
}

// Cin(x) = int_0^x (1 - cos t)/t dt against adaptive quadrature (1e-13), on both sides of the
// series / Ci switch at x = 2.
TEST(dispersion_ClosedForm, CinAgainstQuadrature) {
  for (double x : {1e-6, 1e-3, 0.5, 1.999, 2.001, 7.0, 40.0}) {
    const double q =
        integrate([](double t) { return 2 * std::pow(std::sin(t / 2), 2) / t; }, 0, x);  // 1 - cos = 2 sin^2
    EXPECT_NEAR(cin(x), q, 1e-13 * q) << "x = " << x;
  }
}

// 3D PMB, c = 18K/(pi delta^4): the closed forms against the direct integrals
//   rho omega_L^2 = 2 pi c int_0^delta r dr int_-1^1 (1 - cos(kappa r mu)) mu^2 dmu
//   rho omega_T^2 =   pi c int_0^delta r dr int_-1^1 (1 - cos(kappa r mu)) (1 - mu^2) dmu
// (1e-12, both sides of the series switch), and the long-wave limits 9K/5 and 3K/5 (1e-6).
TEST(dispersion_ClosedForm, ThreeDimensionalPmb) {
  ClosedForm cf;
  cf.dimension = 3;
  cf.micromodulus = "pmb";
  cf.horizon = 1.3;
  cf.density = 2.0;
  const double K = 0.7;
  cf.c = 18 * K / (kPi * std::pow(cf.horizon, 4));
  for (double kap : {0.2, 0.75, 0.8, 3.0, 9.0}) {
    auto inner = [&](double r, bool L) {
      return integrate(
          [&](double mu) { return 2 * std::pow(std::sin(kap * r * mu / 2), 2) * (L ? mu * mu : 1 - mu * mu); }, -1, 1);
    };
    const double IL =
        2 * kPi * cf.c * integrate([&](double r) { return r * inner(r, true); }, 0, cf.horizon) / cf.density;
    const double IT = kPi * cf.c * integrate([&](double r) { return r * inner(r, false); }, 0, cf.horizon) / cf.density;
    const auto w2 = closed_form_omega2(cf, kap);
    EXPECT_NEAR(w2[2], IL, 1e-12 * IL) << kap;
    EXPECT_NEAR(w2[0], IT, 1e-12 * IT) << kap;
  }
  const double kap = 1e-4;
  const auto w2 = closed_form_omega2(cf, kap);
  EXPECT_NEAR(w2[2] * cf.density / (kap * kap), 9 * K / 5, 1e-6 * K);
  EXPECT_NEAR(w2[0] * cf.density / (kap * kap), 3 * K / 5, 1e-6 * K);
}

namespace {
body::AtomSet chain_atoms(int n, double h, double M, double mu) {
  body::AtomSet s;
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
}  // namespace

// Homogenized spring-mass chain (node spacing h/4): every branch of the Bloch analysis over the
// body's period is the chain's omega = 2 sqrt(mu/M)|sin(kappa h/2)| for every weighting function
// (n(x) cancels), 1e-10; rescaled to delta' = 2 delta and 3 delta (bonds landing on nodes), the
// curve follows omega'^2(kappa) = eps^2 omega^2(kappa/eps), eps = delta/delta', 1e-10.
TEST(dispersion_Bodies, HomogenizedChainKeepsItsCurveAndRescalingScalesIt) {
  const double h = 1.0, M = 2.0, mu = 3.0;
  const body::Body atoms = body::build_body(chain_atoms(32, h, M, mu));
  auto chain_w = [&](double k) { return 2 * std::sqrt(mu / M) * std::abs(std::sin(k * h / 2)); };
  const auto pts = chain_points(h, 41);
  for (const auto& [kind, width] :
       std::vector<std::pair<std::string, double>>{{"cosine", 1.3}, {"gaussian", 1.2}, {"tophat", 0.5}}) {
    homogenize::Weighting phi(kind, {width, 1, 1}, 1);
    homogenize::HomogenizeOptions opt;
    opt.spacing = {h / 4, 0, 0};
    const body::Body hom = homogenize::homogenize_body(atoms, phi, opt);
    const Curve c = solve_bands(body_force_constants(hom, BodyLatticeOptions{}), pts);
    for (std::size_t p = 0; p < pts.size(); ++p)
      for (std::size_t b = 0; b < c.nbranch; ++b)
        EXPECT_NEAR(c.w(p, b), chain_w(pts[p].q[0]), 1e-10 * 2 * std::sqrt(mu / M)) << kind;
    std::printf("%s: %zu nodes per period, %zu branches\n", kind.c_str(), c.crystal.nbasis(), c.nbranch);
    for (double factor : {2.0, 3.0}) {
      rescale::RescaleOptions ro;
      ro.horizon = factor * hom.horizon;
      const body::Body r = rescale::rescale_body(hom, ro);
      const double eps = 1 / factor;
      const Curve cr = solve_bands(body_force_constants(r, BodyLatticeOptions{}), pts);
      for (std::size_t p = 0; p < pts.size(); ++p) {
        const double w = eps * chain_w(pts[p].q[0] / eps);
        for (std::size_t b = 0; b < cr.nbranch; ++b)
          EXPECT_NEAR(cr.w(p, b), w, 1e-10 * 2 * std::sqrt(mu / M)) << kind << " x" << factor;
      }
    }
  }
}

// Bad input: a body with a non-finite micromodulus, or not periodic along its dimension.
TEST(dispersion_Bodies, BadBodiesAreRefused) {
  body::Body b = line_body(
      0.1, 5, 1.0, [](double) { return 1.0; }, true);
  b.C[0] = std::nan("");
  EXPECT_THROW(body_force_constants(b, BodyLatticeOptions{}), Error);
  b = line_body(
      0.1, 5, 1.0, [](double) { return 1.0; }, true);
  b.box.periodic[0] = false;
  EXPECT_THROW(body_force_constants(b, BodyLatticeOptions{}), Error);
  b.box.periodic[0] = true;
  b.mass[0] = -1;
  EXPECT_THROW(body_force_constants(b, BodyLatticeOptions{}), Error);
}

// Branch connection by eigenvector overlap through a crossing: a 1D body with two decoupled
// nodes per period 2h, node 0 bonded to its images at +-2h, node 1 to its images at +-4h, has
// omega_0^2 = (2 V C0/rho)(1 - cos 2 kappa h) and omega_1^2 = (2 V C1/rho)(1 - cos 4 kappa h),
// which cross once before X; connected branch j follows curve j on both sides (1e-12),
// where sorting by frequency would swap them.
TEST(dispersion_Bodies, BranchesConnectedThroughCrossings) {
  const double h = 1.0, rho = 1.0, C0 = 1.0, C1 = 3.0;
  body::Body b;
  b.units = "lj";
  b.dimension = 1;
  b.box.len = {2 * h, 1, 1};
  b.box.periodic = {true, false, false};
  b.horizon = 4 * h;
  b.x = {0, 0.5, 0.5, h, 0.5, 0.5};
  b.volume = {h, h};
  b.mass = {rho * h, 2 * rho * h};  // different masses: the nodes are different sites
  b.species = {1, 2};
  b.offsets = {0, 2, 4};
  for (int n = 0; n < 2; ++n)
    for (int s : {-1, 1}) {
      b.partner.push_back(n);
      b.zeta.insert(b.zeta.end(), {s * (n == 0 ? 2 : 4) * h, 0, 0});
      std::array<double, 9> c{};
      c[0] = n == 0 ? C0 : C1;
      b.C.insert(b.C.end(), c.begin(), c.end());
    }
  PathSpec ps;
  ps.lattice = "custom";
  ps.cell = 2 * h * Eigen::Matrix3d::Identity();
  ps.path = "A-X";
  ps.points["A"] = V3(0.02, 0, 0);  // start off q = 0, where both branches are degenerate zeros
  ps.points["X"] = V3(0.5, 0, 0);
  const auto pts = BrillouinPath(ps).sample(301);
  const Curve c = solve_bands(body_force_constants(b, BodyLatticeOptions{}), pts);
  ASSERT_EQ(c.nbranch, 2u);
  const double m0 = rho * h, m1 = 2 * rho * h;
  int crossings = 0;
  double prev = 0;
  for (std::size_t p = 0; p < pts.size(); ++p) {
    const double k = pts[p].q[0];
    const double w0 = std::sqrt(2 * h * h * C0 / m0 * (1 - std::cos(2 * k * h)));
    const double w1 = std::sqrt(2 * h * h * C1 / m1 * (1 - std::cos(4 * k * h)));
    // branch order at the first point is ascending; identify which curve each branch follows there
    const bool first_is_0 = std::sqrt(2 * h * h * C0 / m0 * (1 - std::cos(2 * pts[0].q[0] * h))) <
                            std::sqrt(2 * h * h * C1 / m1 * (1 - std::cos(4 * pts[0].q[0] * h)));
    EXPECT_NEAR(c.w(p, first_is_0 ? 0 : 1), w0, 1e-12 * 4) << "k " << k;
    EXPECT_NEAR(c.w(p, first_is_0 ? 1 : 0), w1, 1e-12 * 4) << "k " << k;
    if (p > 0 && (w0 - w1) * prev < 0) ++crossings;
    prev = w0 - w1;
  }
  EXPECT_EQ(crossings, 1);
}
