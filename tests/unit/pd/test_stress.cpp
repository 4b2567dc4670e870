// The PD stress tensor (cg/pd/stress.hpp) and the static solver (cg/pd/static.hpp) against
// independent references:
//  - homogeneous deformation of periodic bodies: the box average of nu is the first Piola stress
//    d(U/Vol)/dF, U the body's homogeneous energy (cg::body::homogeneous_energy for the family,
//    linear_homogeneous_energy for the linearized bonds, the engine's energy sums for PMB and
//    LPS), by Richardson-extrapolated central differences;
//  - the force-flux identities with a kernel: the surface integral of nu n over a box Q (tensor
//    Gauss-Legendre quadrature on its faces) equals the total bond force on the nodes in Q, and the
//    divergence of nu (central differences) equals the kernel-smoothed internal force density,
//    both from the model's own force loop (compute), not from the pairwise forces;
//  - FIRE equilibrium against the linear elastic solution (elastic tensor of the bonds) and
//    against a long damped-dynamics run.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cg/body/body.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/pd/static.hpp"
#include "cg/pd/stress.hpp"
#include "pd_util.hpp"

using namespace cg::pd;

namespace {

constexpr double kA = 1.5496;  // fcc LJ lattice constant near zero pressure (lj/cut 2.5)
const char* kLj = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";

// fcc LJ crystal of n^3 cubic cells at T = 0 as a statistical body (cg-body).
const cg::body::Body& fcc_atoms() {
  static const cg::body::Body b = [] {
    constexpr int n = 4;
    cg::body::AtomSet a;
    a.box.len = {n * kA, n * kA, n * kA};
    const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          for (const auto& s : basis)
            a.mean.insert(a.mean.end(), {(i + s[0] + 0.25) * kA, (j + s[1] + 0.25) * kA, (k + s[2] + 0.25) * kA});
    a.covariance.assign(3 * a.mean.size(), 0.0);
    a.mass.assign(a.mean.size() / 3, 1.0);
    a.species.assign(a.mass.size(), 1);
    a.potential = kLj;
    return cg::body::build_body(a);
  }();
  return b;
}

// Its homogenized grid body, one node per cubic cell.
const cg::body::Body& fcc_grid() {
  static const cg::body::Body b = [] {
    cg::homogenize::Weighting phi("cubic_spline", {kA / 2, kA / 2, kA / 2}, 3);
    cg::homogenize::HomogenizeOptions opt;
    opt.spacing = {kA, kA, kA};
    return cg::homogenize::homogenize_body(fcc_atoms(), phi, opt);
  }();
  return b;
}

Options quiet() {
  Options o;
  o.contact = false;
  o.dt = 1;
  return o;
}

std::unique_ptr<Simulation> sim_of(const Body& b, std::unique_ptr<Model> m) {
  auto s = test::simulate(b, std::move(m), quiet());
  s->set_time_step(0.2 * s->stable_dt());
  return s;
}

// sum_I V_I nu_I / Vol (row-major 3x3) [E/L^3].
Eigen::Matrix3d box_average(const Simulation& s) {
  const PairForces p = s.pair_forces();
  const auto nu = node_stress(p, s.body().volume.data(), s.size());
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) m(a, c) += s.body().volume[i] * nu[9 * i + static_cast<std::size_t>(3 * a + c)];
  return m / s.body().box.volume();  // per reference volume (first Piola)
}

// dE/dF_ac by central differences, Richardson-extrapolated (error O(h^4)).
template <class E>
Eigen::Matrix3d piola_fd(const E& energy, const Eigen::Matrix3d& F, double h) {
  Eigen::Matrix3d P;
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c) {
      auto d = [&](double e) {
        Eigen::Matrix3d Fp = F, Fm = F;
        Fp(a, c) += e;
        Fm(a, c) -= e;
        return (energy(Fp) - energy(Fm)) / (2 * e);
      };
      P(a, c) = (4 * d(h / 2) - d(h)) / 3;
    }
  return P;
}

const Eigen::Matrix3d kF = Eigen::Vector3d(1.012, 0.994, 1.004).asDiagonal();

// Homogeneous deformation of the engine's periodic body: stretch the box and the nodes by F.
void deform(Simulation& s, const Eigen::Matrix3d& F) { s.stretch_box({F(0, 0), F(1, 1), F(2, 2)}); }

}  // namespace

// Statistical model (nonlinear family) on the atomistic and on the grid body: nu = dW/dF with
// W = homogeneous_energy / Vol. Tolerance 1e-8 of the largest component: the difference
// quotient's truncation is ~1e-11 (h = 2e-3, fourth order) and its round-off ~1e-12 (U ~ 2e3,
// eps U / h over P Vol ~ 1e2).
TEST(PdStress, StatisticalNuIsTheFirstPiolaStressOfTheHomogeneousEnergy) {
  for (const Body* b : {&fcc_atoms(), &fcc_grid()}) {
    auto s = sim_of(*b, make_statistical(*b));
    deform(*s, kF);
    const Eigen::Matrix3d P = box_average(*s);
    const double V0 = b->box.volume();
    const Eigen::Matrix3d ref =
        piola_fd([&](const Eigen::Matrix3d& F) { return cg::body::homogeneous_energy(*b, F); }, kF, 2e-3) / V0;
    EXPECT_LT((P - ref).cwiseAbs().maxCoeff(), 1e-8 * ref.cwiseAbs().maxCoeff()) << b->kind << "\n" << P << "\n" << ref;
  }
}

// linear_tensor on the grid body: nu = dU_lin/dH / Vol (U_lin quadratic: central differences are
// exact up to round-off). The grid-normalized field's grid average is the same number (the
// normalization makes sum_g B dV = 1 per pair exactly).
TEST(PdStress, LinearTensorNuAndItsFieldAreTheDerivativeOfTheLinearizedEnergy) {
  const Body& b = fcc_grid();
  auto s = sim_of(b, make_linear_tensor(Failure{}, b));
  deform(*s, kF);
  const Eigen::Matrix3d P = box_average(*s);
  const double V0 = b.box.volume();
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d ref =
      piola_fd([&](const Eigen::Matrix3d& F) { return cg::body::linear_homogeneous_energy(b, F - I); }, kF, 2e-3) / V0;
  const double tol = 1e-8 * ref.cwiseAbs().maxCoeff();
  EXPECT_LT((P - ref).cwiseAbs().maxCoeff(), tol) << P << "\n" << ref;
  StressGrid g;
  g.box = s->body().box;
  g.shape = {8, 8, 8};
  const cg::density::Kernel K(cg::density::KernelType::quartic_sphere, 0.9 * kA);
  const auto field = stress_field_grid(s->pair_forces(), s->body().x.data(), s->body().volume.data(), g, K, true);
  Eigen::Matrix3d avg = Eigen::Matrix3d::Zero();
  for (std::size_t q = 0; q < g.size(); ++q)
    for (int a = 0; a < 9; ++a)
      avg(a / 3, a % 3) += field[9 * q + static_cast<std::size_t>(a)] / static_cast<double>(g.size());
  EXPECT_LT((avg - ref).cwiseAbs().maxCoeff(), tol) << avg << "\n" << ref;
}

// PMB, LPS (state-based) and linear on a periodic cubic lattice: nu = d(E/Vol)/dF with E the engine's
// energy sum (the laws' energy members, not their forces). Same tolerance and reasons.
TEST(PdStress, PmbLpsAndLinearNuIsTheDerivativeOfTheirEnergy) {
  const double a = 1.0, delta = 3.01 * a;
  std::vector<std::unique_ptr<Model>> models;
  models.push_back(make_pmb(1.0, delta, Failure{}));
  models.push_back(make_lps(1.0, 0.6, delta, Failure{}));
  // linear: its bond's relative displacement is the current minus the reference bond vector, so
  // the stretched periodic box is the affine state it describes (with u = x - x0, as it was, the
  // bonds across the faces saw a jump of (F - 1) L: nu summed to 0 against dW/dF = 1.13).
  models.push_back(make_linear_pmb(1.0, delta));
  for (auto& m : models) {
    const std::string name = m->name();
    Body b = test::block(8, 8, 8, a, 1.0, true, "lj");
    auto s = sim_of(b, std::move(m));
    const std::array<double, 3> L0 = s->box().len;
    auto energy = [&](const Eigen::Matrix3d& F) {
      // Only diagonal F can be imposed on the periodic box; off-diagonal derivatives vanish by
      // the lattice's symmetry and are checked against zero below.
      const std::array<double, 3> st{F(0, 0) * L0[0] / s->box().len[0], F(1, 1) * L0[1] / s->box().len[1],
                                     F(2, 2) * L0[2] / s->box().len[2]};
      s->stretch_box(st);
      return s->thermo().potential;
    };
    Eigen::Matrix3d ref = Eigen::Matrix3d::Zero();
    for (int c = 0; c < 3; ++c) {
      auto d = [&](double e) {
        Eigen::Matrix3d Fp = kF, Fm = kF;
        Fp(c, c) += e;
        Fm(c, c) -= e;
        return (energy(Fp) - energy(Fm)) / (2 * e);
      };
      ref(c, c) = (4 * d(1e-3) - d(2e-3)) / 3 / (L0[0] * L0[1] * L0[2]);
    }
    energy(kF);
    const Eigen::Matrix3d P = box_average(*s);
    EXPECT_LT((P - ref).cwiseAbs().maxCoeff(), 1e-8 * ref.cwiseAbs().maxCoeff()) << name << "\nnu:\n"
                                                                                 << P << "\ndW/dF:\n"
                                                                                 << ref;
  }
}

namespace {

// Gauss-Legendre nodes and weights on [0, 1].
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.resize(static_cast<std::size_t>(n));
  w.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    double z = std::cos(3.141592653589793 * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[static_cast<std::size_t>(i)] = 0.5 * (1 - z);
    w[static_cast<std::size_t>(i)] = 1.0 / ((1 - z * z) * dp * dp);
  }
}

// Random displacements (amplitude amp) of the free nodes: a state out of equilibrium.
void shake(Simulation& s, double amp, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-amp, amp);
  for (double& x : s.x()) x += u(rng);
}

struct FluxCase {
  std::string name;
  std::unique_ptr<Simulation> sim;
  std::array<double, 3> lo, hi;  // the box Q, faces at least the kernel radius from every node
  double radius;
};

// The surface integral of nu_psi n over the faces of Q: panels x GL points per panel per axis.
Eigen::Vector3d surface_integral(const Simulation& s, const PairForces& p, const cg::density::Kernel& K,
                                 const FluxCase& c, int panels, int order) {
  std::vector<double> gx, gw;
  gauss_legendre(order, gx, gw);
  std::vector<std::array<double, 3>> pts;
  std::vector<double> wts;
  std::vector<int> face;
  for (int ax = 0; ax < 3; ++ax)
    for (int side = 0; side < 2; ++side) {
      const int u = (ax + 1) % 3, v = (ax + 2) % 3;
      const double hu = (c.hi[u] - c.lo[u]) / panels, hv = (c.hi[v] - c.lo[v]) / panels;
      for (int a = 0; a < panels; ++a)
        for (int b = 0; b < panels; ++b)
          for (int i = 0; i < order; ++i)
            for (int j = 0; j < order; ++j) {
              std::array<double, 3> x{};
              x[ax] = side ? c.hi[ax] : c.lo[ax];
              x[u] = c.lo[u] + (a + gx[i]) * hu;
              x[v] = c.lo[v] + (b + gx[j]) * hv;
              pts.push_back(x);
              wts.push_back(gw[i] * gw[j] * hu * hv * (side ? 1.0 : -1.0));
              face.push_back(ax);
            }
    }
  const auto nu = stress_field_points(p, s.body().x.data(), s.body().volume.data(), pts, s.body().box, K);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (std::size_t q = 0; q < pts.size(); ++q)
    for (int a = 0; a < 3; ++a) t[a] += wts[q] * nu[9 * q + static_cast<std::size_t>(3 * a + face[q])];
  return t;
}

std::vector<FluxCase> flux_cases() {
  std::vector<FluxCase> out;
  const double a = 1.0;
  auto lattice = [&](std::unique_ptr<Model> m, const std::string& name) {
    FluxCase c{name, sim_of(test::block(7, 7, 7, a, 1.0, false, "lj"), std::move(m)), {2, 2, 1}, {5, 5, 4}, 0.45};
    return c;
  };
  out.push_back(lattice(make_pmb(1.0, 2.01, Failure{}), "pmb"));
  out.push_back(lattice(make_lps(1.0, 0.6, 2.01, Failure{}), "lps"));
  const Body& gr = fcc_grid();
  out.push_back({"linear_tensor grid",
                 sim_of(gr, make_linear_tensor(Failure{}, gr)),
                 {kA, kA, kA},
                 {3 * kA, 2 * kA, 3 * kA},
                 0.45 * kA});
  return out;
}

}  // namespace

// Force flux: with no node within the kernel radius of dQ, the surface integral of nu_psi n
// equals sum_{I in Q} V_I f_I exactly; the face quadrature (GL of order 6 on panels of half
// the radius) integrates the piecewise-smooth B to ~1e-7 of the force scale, hence the
// bound 1e-5 of sum |V_I f_I| over Q. The divergence of nu_psi by central differences
// (h = 1e-4 R: truncation ~1e-8, round-off ~1e-11) equals sum_I V_I f_I psi(x - x_I) to 1e-6
// of its largest magnitude at the points.
TEST(PdStress, SurfaceIntegralAndDivergenceEqualTheInternalForces) {
  for (auto& c : flux_cases()) {
    Simulation& s = *c.sim;
    shake(s, 0.01 * s.body().lattice_spacing, 7);
    s.compute_forces_only();
    const auto& f = s.force_density();
    const auto& x0 = s.body().x;
    const auto& V = s.body().volume;
    Eigen::Vector3d inside = Eigen::Vector3d::Zero();
    double scale = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      bool in = true;
      for (int d = 0; d < 3; ++d)
        in = in && x0[3 * i + static_cast<std::size_t>(d)] > c.lo[d] &&
             x0[3 * i + static_cast<std::size_t>(d)] < c.hi[d];
      if (!in) continue;
      for (int d = 0; d < 3; ++d) {
        inside[d] += V[i] * f[3 * i + static_cast<std::size_t>(d)];
        scale += std::abs(V[i] * f[3 * i + static_cast<std::size_t>(d)]);
      }
    }
    const cg::density::Kernel K(cg::density::KernelType::quartic_sphere, c.radius);
    const PairForces p = s.pair_forces();
    const int panels = static_cast<int>(std::ceil((c.hi[0] - c.lo[0]) / (0.5 * c.radius)));
    const Eigen::Vector3d flux = surface_integral(s, p, K, c, panels, 6);
    EXPECT_LT((flux - inside).cwiseAbs().maxCoeff(), 1e-5 * scale)
        << c.name << ": flux " << flux.transpose() << " forces " << inside.transpose();
    // Divergence at points inside Q.
    const double h = 1e-4 * c.radius;
    std::vector<std::array<double, 3>> pts;
    std::vector<std::array<double, 3>> centres;
    std::mt19937_64 rng(3);
    for (int k = 0; k < 4; ++k) {
      std::array<double, 3> x{};
      // near a node inside Q (the smoothed force density vanishes farther than R from every node)
      const std::size_t node = std::uniform_int_distribution<std::size_t>(0, s.size() - 1)(rng);
      bool in = true;
      for (int d = 0; d < 3; ++d) {
        x[d] = x0[3 * node + static_cast<std::size_t>(d)] +
               std::uniform_real_distribution<double>(-0.3, 0.3)(rng) * c.radius;
        in = in && x[d] > c.lo[d] && x[d] < c.hi[d];
      }
      if (!in) {
        --k;
        continue;
      }
      centres.push_back(x);
      for (int d = 0; d < 3; ++d)
        for (int sgn : {1, -1}) {
          auto y = x;
          y[d] += sgn * h;
          pts.push_back(y);
        }
    }
    const auto nu = stress_field_points(p, x0.data(), V.data(), pts, s.body().box, K);
    for (std::size_t k = 0; k < centres.size(); ++k) {
      Eigen::Vector3d div = Eigen::Vector3d::Zero(), ref = Eigen::Vector3d::Zero();
      for (int d = 0; d < 3; ++d) {
        const std::size_t pp = 6 * k + 2 * static_cast<std::size_t>(d);
        for (int a = 0; a < 3; ++a)
          div[a] += (nu[9 * pp + static_cast<std::size_t>(3 * a + d)] -
                     nu[9 * (pp + 1) + static_cast<std::size_t>(3 * a + d)]) /
                    (2 * h);
      }
      for (std::size_t i = 0; i < s.size(); ++i) {
        Eigen::Vector3d r(centres[k][0] - x0[3 * i], centres[k][1] - x0[3 * i + 1], centres[k][2] - x0[3 * i + 2]);
        r = s.body().box.minimum_image(r);
        const double w = K(r);
        for (int a = 0; a < 3; ++a) ref[a] += w * V[i] * f[3 * i + static_cast<std::size_t>(a)];
      }
      EXPECT_LT((div - ref).cwiseAbs().maxCoeff(), 1e-6 * ref.cwiseAbs().maxCoeff())
          << c.name << ": div " << div.transpose() << " ref " << ref.transpose();
    }
  }
}

// Uniaxial strain eps_xx = 1e-4 of the periodic linear_tensor grid body, started from random
// node displacements: FIRE ends on the affine map (to 1e-6 of eps a, after removing the rigid
// translation the random start leaves) with the stress of linear elasticity,
// nu = nu(0) + c : H (c the bonds' elastic tensor, cg::body::elastic_tensor; nu(0) the
// reference stress dU_lin/dH at H = 0 from linear_homogeneous_energy), to 1e-6 of |c : H|.
TEST(PdStatic, FireFindsTheLinearElasticSolutionOfUniaxialStrain) {
  const Body& b = fcc_grid();
  auto s = sim_of(b, make_linear_tensor(Failure{}, b));
  const double eps = 1e-4;
  s->stretch_box({1 + eps, 1, 1});
  shake(*s, 1e-3 * kA, 11);
  StaticOptions o;
  o.relative_tolerance = 1e-14;
  const StaticResult r = minimize_fire(*s, o);
  ASSERT_TRUE(r.converged) << r.iterations << " " << r.max_force << " " << r.tolerance;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  const auto& x0 = s->body().x;
  const std::size_t n = s->size();
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d)
      mean[d] += (s->x()[3 * i + static_cast<std::size_t>(d)] -
                  x0[3 * i + static_cast<std::size_t>(d)] * (d == 0 ? 1 + eps : 1.0)) /
                 static_cast<double>(n);
  double err = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d)
      err = std::max(err, std::abs(s->x()[3 * i + static_cast<std::size_t>(d)] -
                                   x0[3 * i + static_cast<std::size_t>(d)] * (d == 0 ? 1 + eps : 1.0) - mean[d]));
  EXPECT_LT(err, 1e-6 * eps * kA) << r.iterations << " iterations";
  const Eigen::Matrix<double, 9, 9> c = cg::body::elastic_tensor(b);
  Eigen::Matrix<double, 9, 1> H = Eigen::Matrix<double, 9, 1>::Zero();
  H[0] = eps;
  const Eigen::Matrix<double, 9, 1> cH = c * H;
  const Eigen::Matrix3d nu0 = piola_fd(
                                  [&](const Eigen::Matrix3d& F) {
                                    return cg::body::linear_homogeneous_energy(b, F - Eigen::Matrix3d::Identity());
                                  },
                                  Eigen::Matrix3d::Identity(), 1e-3) /
                              b.box.volume();
  const Eigen::Matrix3d P = box_average(*s);
  for (int a = 0; a < 9; ++a)
    EXPECT_NEAR(P(a / 3, a % 3), nu0(a / 3, a % 3) + cH[a], 1e-6 * cH.cwiseAbs().maxCoeff()) << "component " << a;
}

// A PMB bar clamped at x = 0 and pulled by a prescribed displacement at the far end (periodic
// in y, z): FIRE and a long damped run (Langevin at T = 0, tau =
// 100 dt: under-damped modes decay as exp(-t/(2 tau)), e^-100 over 20000 steps) reach the same
// positions to 5e-10 of the end displacement (1e-11). Measured: 3.2e-12 at FIRE's relative
// tolerance 1e-14 (the test's); 1.2e-11 at 1e-13, 1.3e-11 at 1e-12, 1.5e-8 at 1e-10, so any
// looser tolerance fails; the damped run itself is exact to < 4e-14 (FIRE at 1e-15 lands
// there), so the bound measures FIRE's stopping point, not the reference.
TEST(PdStatic, FireEqualsLongDampedDynamics) {
  auto make = [](const std::string& ens) {
    Body b = test::block(24, 5, 5, 1.0, 1.0, false, "lj");
    b.box.periodic = {false, true, true};
    Options o = quiet();
    o.ensemble = ens;
    o.tau = 0;
    BoundaryCondition clamp, pull;
    clamp.kind = BoundaryCondition::Kind::fixed;
    clamp.lo = {-1, -1, -1};
    clamp.hi = {1.6, 10, 10};
    pull.kind = BoundaryCondition::Kind::displacement;
    pull.lo = {22.4, -1, -1};
    pull.hi = {30, 10, 10};
    pull.value = {0.02, 0.005, 0};
    o.boundaries = {clamp, pull};
    sort_morton(b);
    auto s = std::make_unique<Simulation>(std::move(b), make_pmb(1.0, 2.01, Failure{}), o);
    s->set_time_step(0.3 * s->stable_dt());
    return s;
  };
  auto fire = make("nve");
  StaticOptions so;
  so.relative_tolerance = 1e-14;
  const StaticResult r = minimize_fire(*fire, so);
  ASSERT_TRUE(r.converged);
  // tau = 100 dt (set_time_step's default): every mode decays at least as exp(-t/(2 tau)),
  // e^-100 over the run.
  auto damped = make("langevin");
  damped->setup();
  damped->run(20000);
  double err = 0;
  for (std::size_t i = 0; i < fire->size(); ++i) {
    // nodes are in the same (Morton) order in both
    for (int d = 0; d < 3; ++d)
      err = std::max(err, std::abs(fire->x()[3 * i + static_cast<std::size_t>(d)] -
                                   damped->x()[3 * i + static_cast<std::size_t>(d)]));
  }
  EXPECT_LT(err, 5e-10 * 0.02) << "FIRE " << r.iterations << " iterations";
}
