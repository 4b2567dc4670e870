// cg-pd runs the bodies the pipeline builds with the physics they define (model linear_tensor:
// the body's linearized bonds f = f0 + C eta), checked against independent references: the
// body's linearized energy summed directly from its file arrays, and the crystal's own long-wave
// sound speeds from LAMMPS energies of the deformed crystal.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cg/body/body.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/rescale/rescale.hpp"
#include "pd_util.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg::pd;

namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kA = 1.5496;  // fcc lattice constant (near zero pressure for lj/cut 2.5)
const char* kLj = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
const std::vector<std::string> kPair = {"pair_style lj/cut 2.5", "pair_coeff * * 1.0 1.0"};

std::vector<std::string> fcc_setup(int nx, int ny, int nz) {
  char lat[64];
  std::snprintf(lat, sizeof lat, "lattice fcc %.17g", 4.0 / (kA * kA * kA));  // lj: reduced density
  return {"units lj",
          "atom_style atomic",
          "boundary p p p",
          lat,
          "region box prism 0 " + std::to_string(nx) + " 0 " + std::to_string(ny) + " 0 " + std::to_string(nz) +
              " 0 0 0 units lattice",
          "create_box 1 box",
          "create_atoms 1 box",
          "mass 1 1.0"};
}

cg::body::AtomSet atoms_of(const cg::testing::LammpsRef& ref, const std::string& potential) {
  cg::body::AtomSet a;
  a.units = "lj";
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 1.0);
  a.species = ref.type;
  a.potential = potential;
  return a;
}

// The fcc LJ crystal of 48 x 2 x 2 cells (long along x for long waves) and its [100] long-wave
// speeds from LAMMPS: rho c_L^2 = d^2(E/V)/dH_xx^2, rho c_T^2 = d^2(E/V)/dH_yx^2 (H the
// displacement gradient: the acoustic tensor of the possibly pre-stressed crystal), Richardson
// second differences of energies at |H| <= 2e-3 (truncation ~1e-8, LAMMPS round-off ~1e-8).
struct Crystal {
  cg::body::Body atoms;
  double rho = 0, cL = 0, cT = 0;
};

const Crystal& crystal() {
  static const Crystal c = [] {
    constexpr int nx = 48, ny = 2, nz = 2;
    const auto ref = cg::testing::run_lammps([&] {
      auto s = fcc_setup(nx, ny, nz);
      s.insert(s.end(), kPair.begin(), kPair.end());
      return s;
    }());
    Crystal out;
    out.atoms = cg::body::build_body(atoms_of(ref, kLj));
    const double V = ref.box.volume();
    out.rho = static_cast<double>(ref.natoms()) / V;
    auto E = [&](int r, int col) {
      return [&, r, col](double e) {
        Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
        F(r, col) += e;
        return cg::testing::deformed_energy(fcc_setup(nx, ny, nz), kPair, F, ref.box.len[0], ref.box.len[1],
                                            ref.box.len[2]);
      };
    };
    out.cL = std::sqrt(cg::testing::second_derivative(E(0, 0), 2e-3) / V / out.rho);
    out.cT = std::sqrt(cg::testing::second_derivative(E(1, 0), 2e-3) / V / out.rho);
    return out;
  }();
  return c;
}

cg::body::Body homogenized(const cg::body::Body& atoms) {
  cg::homogenize::Weighting phi("cubic_spline", {kA / 2, kA / 2, kA / 2}, 3);
  cg::homogenize::HomogenizeOptions opt;
  opt.spacing = {kA, kA, kA};  // one node per cubic cell
  return cg::homogenize::homogenize_body(atoms, phi, opt);
}

cg::body::Body rescaled(const cg::body::Body& hom) {
  cg::rescale::RescaleOptions opt;
  opt.horizon = 2 * kA;
  return cg::rescale::rescale_body(hom, opt);
}

std::unique_ptr<Simulation> run_of(const Body& b, std::unique_ptr<Model> m, double dt_fraction = 0.1) {
  Options o;
  o.contact = false;
  o.dt = 1;
  const double dtc = Simulation(b, make_linear_tensor(Failure{}, b), o).stable_dt();
  o.dt = dt_fraction * dtc;
  return cg::pd::test::simulate(b, std::move(m), o);
}

// [100] standing waves of the body: u_x and u_y = A (sin k1 x + sin k2 x), k1 = 2 pi / Lx,
// k2 = 2 k1 (normal modes of a periodic Bravais body). Each mode's amplitude, the mass-weighted
// projection of u on sin(k x), follows cos(omega t); omega from its zero crossings (linear
// interpolation between steps) over two periods. c(k) = omega/k, and the long-wave speed by
// Richardson extrapolation in k^2: c0 = (4 c(k1) - c(k2)) / 3 (dispersion is even in k).
struct Speeds {
  double cL = 0, cT = 0, cL1 = 0, cT1 = 0;  // long-wave, and at k1 itself
};

Speeds standing_waves(const Body& b, std::unique_ptr<Model> model) {
  auto sim = run_of(b, std::move(model));
  const Body& body = sim->body();
  const std::size_t n = sim->size();
  const double Lx = body.box.len[0], k1 = 2 * kPi / Lx, A = 1e-4 * kA;
  const double ks[2] = {k1, 2 * k1};
  for (std::size_t i = 0; i < n; ++i) {
    const double x = body.x[3 * i];
    const double u = A * (std::sin(ks[0] * x) + std::sin(ks[1] * x));
    sim->x()[3 * i] = x + u;
    sim->x()[3 * i + 1] = body.x[3 * i + 1] + u;
  }
  // signal s = 2 q + c: mode q (0: k1, 1: k2) of component c (0: x, 1: y)
  std::vector<double> prev(4), t_first(4, -1), t_last(4, -1);
  std::vector<int> count(4, 0);
  std::vector<double> wq[2];  // m_i sin(k_q x_i) / sum m sin^2
  for (int q = 0; q < 2; ++q) {
    double den = 0;
    for (std::size_t i = 0; i < n; ++i) {
      wq[q].push_back(body.mass[i] * std::sin(ks[q] * body.x[3 * i]));
      den += wq[q].back() * std::sin(ks[q] * body.x[3 * i]);
    }
    for (double& w : wq[q]) w /= den;
  }
  auto project = [&](std::vector<double>& p) {
    for (std::size_t s = 0; s < 4; ++s) {
      const std::size_t q = s / 2, c = s % 2;
      double num = 0;
      for (std::size_t i = 0; i < n; ++i) num += wq[q][i] * (sim->x()[3 * i + c] - body.x[3 * i + c]);
      p[s] = num;
    }
  };
  project(prev);
  std::vector<double> cur(4);
  const double dt = sim->options().dt;
  for (long step = 1; step < 2000000; ++step) {
    sim->step();
    project(cur);
    for (std::size_t s = 0; s < 4; ++s) {
      if ((prev[s] > 0) != (cur[s] > 0)) {
        const double t = (static_cast<double>(step) - 1 + prev[s] / (prev[s] - cur[s])) * dt;
        if (count[s] == 0) t_first[s] = t;
        t_last[s] = t;
        ++count[s];
      }
      prev[s] = cur[s];
    }
    if (*std::min_element(count.begin(), count.end()) >= 5) break;
  }
  Speeds out;
  double c[4];
  for (std::size_t s = 0; s < 4; ++s) {
    EXPECT_GE(count[s], 5) << "signal " << s;
    const double half_period = (t_last[s] - t_first[s]) / (count[s] - 1);
    c[s] = (kPi / half_period) / ks[s / 2];
  }
  out.cL1 = c[0];
  out.cT1 = c[1];
  out.cL = (4 * c[0] - c[2]) / 3;
  out.cT = (4 * c[1] - c[3]) / 3;
  return out;
}

// The body's linearized energy summed straight from its arrays (docs/schemas/body.md):
// U = 1/2 sum_I V_I sum_J V_J (f0.eta + 1/2 eta.C eta), eta = u_J - u_I (fixed box, unwrapped).
double direct_linear_energy(const Body& b, const std::vector<double>& y) {
  double U = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(b.partner[k]);
      double eta[3], w = 0;
      for (std::size_t d = 0; d < 3; ++d) eta[d] = (y[3 * j + d] - b.x[3 * j + d]) - (y[3 * i + d] - b.x[3 * i + d]);
      for (std::size_t r = 0; r < 3; ++r) {
        w += b.f0[3 * k + r] * eta[r];
        for (std::size_t c = 0; c < 3; ++c) w += 0.5 * eta[r] * b.C[9 * k + 3 * r + c] * eta[c];
      }
      U += 0.5 * b.volume[i] * b.volume[j] * w;
    }
  return U;
}

}  // namespace

// linear_tensor on an atomistic fcc body with random reference positions (f0 unbalanced) and on
// its homogenized grid body: the engine's energy equals the body's linearized energy summed
// directly from the arrays (1e-10), its forces are minus that energy's gradient by central
// differences (1e-8 of the largest force; the energy is quadratic, so the differences are exact
// but for round-off), and a rigid translation changes no force (1e-12 of the largest).
TEST(pdBodyModels, LinearTensorForcesAreTheGradientOfTheBodysEnergy) {
  auto setup = fcc_setup(3, 3, 3);
  setup.push_back("displace_atoms all random 0.05 0.05 0.05 8642 units box");
  setup.insert(setup.end(), kPair.begin(), kPair.end());
  const Body atoms = cg::body::build_body(atoms_of(cg::testing::run_lammps(setup), kLj));
  for (const Body& b : {atoms, homogenized(atoms)}) {
    Options o;
    o.dt = 1e-3;
    o.contact = false;
    auto sim = cg::pd::test::simulate(b, make_linear_tensor(Failure{}, b), o);
    const Body& body = sim->body();
    const std::size_t n = sim->size();
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-0.02, 0.02);
    for (std::size_t k = 0; k < 3 * n; ++k) sim->x()[k] = body.x[k] + u(rng);
    sim->compute_forces_only();
    std::vector<double> F(3 * n);
    double fmax = 0;
    for (std::size_t k = 0; k < 3 * n; ++k) {
      F[k] = sim->force_density()[k] * body.volume[k / 3];
      fmax = std::max(fmax, std::abs(F[k]));
    }
    ASSERT_GT(fmax, 0.0);
    const double U = sim->thermo().potential, Ud = direct_linear_energy(body, sim->x());
    EXPECT_NEAR(U, Ud, 1e-10 * std::abs(Ud)) << body.kind;
    EXPECT_LT(cg::pd::test::gradient_error(*sim, F, cg::pd::test::every(7, n), 1e-4), 1e-8 * fmax) << body.kind;
    for (std::size_t k = 0; k < 3 * n; ++k) sim->x()[k] += (k % 3 == 0 ? 0.3 : k % 3 == 1 ? -0.2 : 0.1);
    sim->compute_forces_only();
    double dmax = 0;
    for (std::size_t k = 0; k < 3 * n; ++k)
      dmax = std::max(dmax, std::abs(sim->force_density()[k] * body.volume[k / 3] - F[k]));
    EXPECT_LT(dmax, 1e-12 * fmax) << body.kind;
  }
}

// At the reference positions the force density on node I is sum_J V_J f0_IJ, summed directly
// from the body's arrays (1e-12 of the largest), on a crystal with jittered atoms where it is not
// zero; a perfect periodic crystal's bonds are balanced: zero at every node (1e-12 of the
// largest sum over a node's bonds of V_J |f0_IJ|), for the atomistic, homogenized and rescaled
// bodies.
TEST(pdBodyModels, ReferenceForcesBalanceInAPeriodicCrystal) {
  {
    auto setup = fcc_setup(3, 3, 3);
    setup.push_back("displace_atoms all random 0.05 0.05 0.05 8642 units box");
    setup.insert(setup.end(), kPair.begin(), kPair.end());
    const Body b = cg::body::build_body(atoms_of(cg::testing::run_lammps(setup), kLj));
    Options o;
    o.dt = 1e-3;
    o.contact = false;
    auto sim = cg::pd::test::simulate(b, make_linear_tensor(Failure{}, b), o);
    sim->compute_forces_only();
    const Body& sb = sim->body();
    double err = 0, fmax = 0;
    for (std::size_t i = 0; i < sb.nodes(); ++i)
      for (std::size_t d = 0; d < 3; ++d) {
        double f = 0;
        for (auto k = static_cast<std::size_t>(sb.offsets[i]); k < static_cast<std::size_t>(sb.offsets[i + 1]); ++k)
          f += sb.volume[static_cast<std::size_t>(sb.partner[k])] * sb.f0[3 * k + d];
        err = std::max(err, std::abs(sim->force_density()[3 * i + d] - f));
        fmax = std::max(fmax, std::abs(f));
      }
    EXPECT_GT(fmax, 0.0);
    EXPECT_LT(err, 1e-12 * fmax);
  }
  const Body& atoms = crystal().atoms;
  const Body hom = homogenized(atoms);
  for (const Body& b : {atoms, hom, rescaled(hom)}) {
    double scale = 0;  // largest sum over a node's bonds of V_J |f0_IJ|
    for (std::size_t i = 0; i < b.nodes(); ++i) {
      double sum = 0;
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k)
        sum += b.volume[static_cast<std::size_t>(b.partner[k])] *
               std::hypot(b.f0[3 * k], b.f0[3 * k + 1], b.f0[3 * k + 2]);
      scale = std::max(scale, sum);
    }
    Options o;
    o.dt = 1e-3;
    o.contact = false;
    auto sim = cg::pd::test::simulate(b, make_linear_tensor(Failure{}, b), o);
    sim->compute_forces_only();
    double fmax = 0;
    for (double f : sim->force_density()) fmax = std::max(fmax, std::abs(f));
    std::printf("%-12s |f| %.3g of sum V|f0| %.3g\n", b.kind.c_str(), fmax, scale);
    EXPECT_GT(scale, 0.0) << b.kind;
    EXPECT_LT(fmax, 1e-12 * scale) << b.kind;
  }
}

// The fcc LJ chain of bodies (atomistic, homogenized with one node per cubic cell, rescaled to
// horizon 2a) run in cg-pd with linear_tensor: the measured [100] long-wave longitudinal and
// transverse speeds equal the crystal's from LAMMPS within 1e-3 (measured: 4e-7 atomistic,
// 3e-5 and 5e-5 for the grid bodies, the residual of the k^2 extrapolation; the bound the issue
// asks is 1e-2).
TEST(pdBodyModels, FccLjWaveSpeedsEqualTheCrystals) {
  const Crystal& c = crystal();
  const Body hom = homogenized(c.atoms);
  const Body res = rescaled(hom);
  std::printf("crystal (LAMMPS): c_L %.6f  c_T %.6f  rho %.6f\n", c.cL, c.cT, c.rho);
  for (const Body* b : {&c.atoms, &hom, &res}) {
    const Speeds s = standing_waves(*b, make_linear_tensor(Failure{}, *b));
    std::printf("%-12s linear_tensor: c_L %.6f (%+.2e)  c_T %.6f (%+.2e); at k1: %.6f %.6f\n", b->kind.c_str(), s.cL,
                s.cL / c.cL - 1, s.cT, s.cT / c.cT - 1, s.cL1, s.cT1);
    EXPECT_NEAR(s.cL, c.cL, 1e-3 * c.cL) << b->kind;
    EXPECT_NEAR(s.cT, c.cT, 1e-3 * c.cT) << b->kind;
  }
}

// The harmonic chain (mu = M = h = 1, 64 atoms, periodic) as a 1D atomistic body run in cg-pd as
// 1D: a standing wave u = A sin(kappa x) oscillates at the chain's omega = 2 sqrt(mu/M)
// |sin(kappa h/2)| within 1e-5 (velocity Verlet's (omega dt)^2/24 is 4e-6 at dt = 0.01; the
// issue's bound is 1e-3); nodes never leave the line, and the temperature counts one degree of
// freedom per node.
TEST(pdBodyModels, ChainStandingWaveIn1D) {
  constexpr int N = 64;
  cg::body::AtomSet a;
  a.units = "lj";
  a.dimension = 1;
  a.box.lo = {0, -0.5, -0.5};
  a.box.len = {double(N), 1, 1};
  a.box.periodic = {true, false, false};
  for (int k = 0; k < N; ++k) a.mean.insert(a.mean.end(), {k + 0.25, 0.0, 0.0});
  a.covariance.assign(9 * N, 0.0);
  a.mass.assign(N, 1.0);
  a.species.assign(N, 1);
  a.potential = "style='harmonic'\nspring=1.0\nr0=1.0\n";
  const Body chain = cg::body::build_body(a);
  ASSERT_EQ(chain.dimension, 1);
  for (const int m : {1, 5, 16}) {
    Options o;
    o.dt = 0.01;
    o.contact = false;
    auto sim = cg::pd::test::simulate(chain, make_linear_tensor(Failure{}, chain), o);
    const Body& b = sim->body();
    const double kappa = 2 * kPi * m / N, A = 1e-3;
    std::vector<double> w(N);
    double den = 0;
    for (std::size_t i = 0; i < b.nodes(); ++i) {
      w[i] = std::sin(kappa * b.x[3 * i]);
      den += w[i] * w[i];
      sim->x()[3 * i] = b.x[3 * i] + A * w[i];
      sim->x()[3 * i + 1] = b.x[3 * i + 1] + 0.1;  // off the line: a 1D body ignores it (stays)
    }
    auto amp = [&] {
      double s = 0;
      for (std::size_t i = 0; i < b.nodes(); ++i) s += w[i] * (sim->x()[3 * i] - b.x[3 * i]);
      return s / den;
    };
    const double omega = 2 * std::abs(std::sin(kappa / 2));
    double prev = amp(), first = -1, last = -1;
    int crossings = 0;
    for (long step = 1; crossings < 6; ++step) {
      sim->step();
      const double cur = amp();
      if ((prev > 0) != (cur > 0)) {
        const double t = (static_cast<double>(step) - 1 + prev / (prev - cur)) * o.dt;
        if (crossings++ == 0) first = t;
        last = t;
      }
      prev = cur;
      ASSERT_LT(step, 1000000);
    }
    const double measured = kPi * (crossings - 1) / (last - first);
    EXPECT_NEAR(measured, omega, 1e-5 * omega) << "mode " << m;
    for (std::size_t i = 0; i < b.nodes(); ++i) {
      ASSERT_EQ(sim->x()[3 * i + 1], b.x[3 * i + 1] + 0.1);
      ASSERT_EQ(sim->x()[3 * i + 2], b.x[3 * i + 2]);
    }
    const ThermoRow t = sim->thermo();
    EXPECT_NEAR(t.temperature, 2 * t.kinetic / N, 1e-12 * t.temperature);
  }
}

// EAM copper (Cu_u3, metal units) linearized atomistic body (bonds from the analytic force
// constants, reaching 2 x cutoff) run in cg-pd: its [100] long-wave speeds equal the acoustic
// tensor of the atoms from LAMMPS energies (rho c^2 = d^2(E/V)/dH^2) within 1e-3 (the issue's
// bound is 1e-2).
TEST(pdBodyModels, EamCopperWaveSpeedsEqualTheAtoms) {
  constexpr int nx = 32, ny = 2, nz = 2;
  const std::string file = "/usr/share/lammps/potentials/Cu_u3.eam";
  const std::vector<std::string> setup = {"units metal",
                                          "atom_style atomic",
                                          "boundary p p p",
                                          "lattice fcc 3.615",
                                          "region box prism 0 " + std::to_string(nx) + " 0 " + std::to_string(ny) +
                                              " 0 " + std::to_string(nz) + " 0 0 0 units lattice",
                                          "create_box 1 box",
                                          "create_atoms 1 box",
                                          "mass 1 63.55"};
  const std::vector<std::string> pair = {"pair_style eam", "pair_coeff * * " + file};
  auto all = setup;
  all.insert(all.end(), pair.begin(), pair.end());
  const auto ref = cg::testing::run_lammps(all);
  cg::body::AtomSet a = atoms_of(ref, "style='eam'\nfile='" + file + "'\n");
  a.units = "metal";
  a.mass.assign(ref.natoms(), 63.55);
  const Body b = cg::body::build_body(a);
  ASSERT_TRUE(b.embedded);
  const double V = ref.box.volume(), rho = 63.55 * static_cast<double>(ref.natoms()) / V;
  const double mvv2e = cg::units("metal").mvv2e;
  auto E = [&](int r, int col) {
    return [&, r, col](double e) {
      Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
      F(r, col) += e;
      return cg::testing::deformed_energy(setup, pair, F, ref.box.len[0], ref.box.len[1], ref.box.len[2]);
    };
  };
  const double cL = std::sqrt(cg::testing::second_derivative(E(0, 0), 2e-3) / (V * rho * mvv2e));
  const double cT = std::sqrt(cg::testing::second_derivative(E(1, 0), 2e-3) / (V * rho * mvv2e));
  const Speeds s = standing_waves(b, make_linear_tensor(Failure{}, b));
  std::printf("Cu_u3: atoms c_L %.6f c_T %.6f A/ps; body c_L %.6f (%+.2e) c_T %.6f (%+.2e)\n", cL, cT, s.cL,
              s.cL / cL - 1, s.cT, s.cT / cT - 1);
  EXPECT_NEAR(s.cL, cL, 1e-3 * cL);
  EXPECT_NEAR(s.cT, cT, 1e-3 * cT);
}

namespace {
// fcc LJ 3 x 3 x 3 with jittered atoms, as LAMMPS has it.
cg::testing::LammpsRef jittered_fcc(const std::vector<std::string>& extra = {}) {
  auto setup = fcc_setup(3, 3, 3);
  setup.push_back("displace_atoms all random 0.05 0.05 0.05 8642 units box");
  setup.insert(setup.end(), extra.begin(), extra.end());
  setup.insert(setup.end(), kPair.begin(), kPair.end());
  return cg::testing::run_lammps(setup);
}

// Largest |f_engine V - f_lammps| over atoms (ids map nodes to atoms) and the largest |f_lammps|.
std::pair<double, double> force_error(const Simulation& sim, const cg::testing::LammpsRef& ref) {
  double err = 0, scale = 0;
  for (std::size_t i = 0; i < sim.size(); ++i) {
    const auto a = static_cast<std::size_t>(sim.body().id[i] - 1);
    for (std::size_t d = 0; d < 3; ++d) {
      err = std::max(err, std::abs(sim.force_density()[3 * i + d] * sim.body().volume[i] - ref.f[3 * a + d]));
      scale = std::max(scale, std::abs(ref.f[3 * a + d]));
    }
  }
  return {err, scale};
}
}  // namespace

// statistical on a T = 0 atomistic body is the MD: forces and energy equal LAMMPS' for the
// jittered crystal it was built from (1e-10) and for that crystal stretched by 1% along x
// (periodic images follow the box: 1e-10).
TEST(pdBodyModels, StatisticalAtZeroTemperatureIsTheMd) {
  const auto ref = jittered_fcc();
  const Body b = cg::body::build_body(atoms_of(ref, kLj));
  Options o;
  o.dt = 1e-3;
  o.contact = false;
  auto sim = cg::pd::test::simulate(b, make_statistical(b), o);
  sim->compute_forces_only();
  auto [err, scale] = force_error(*sim, ref);
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(err, 1e-10 * scale);
  EXPECT_NEAR(sim->thermo().potential, ref.pe, 1e-10 * std::abs(ref.pe));
  const double L = ref.box.len[0];
  char cmd[160];
  std::snprintf(cmd, sizeof cmd, "change_box all x final 0 %.17g remap units box", 1.01 * L);
  const auto stretched = jittered_fcc({cmd});
  sim->stretch_box({1.01, 1, 1});
  sim->compute_forces_only();
  std::tie(err, scale) = force_error(*sim, stretched);
  EXPECT_LT(err, 1e-10 * scale);
  EXPECT_NEAR(sim->thermo().potential, stretched.pe, 1e-10 * std::abs(stretched.pe));
}

namespace {
// A thermal atomistic body: the fcc crystal's atoms with isotropic position covariances
// sigma^2 (sigma^2 = 0.002 is about T* = 0.05), so Phi_b is the Gauss-Hermite average.
Body thermal_body(double sigma2 = 0.002, const char* potential = kLj) {
  auto setup = fcc_setup(3, 3, 3);
  setup.insert(setup.end(), kPair.begin(), kPair.end());
  auto a = atoms_of(cg::testing::run_lammps(setup), potential);
  for (std::size_t k = 0; k < a.natoms(); ++k)
    for (std::size_t d = 0; d < 3; ++d) a.covariance[9 * k + 4 * d] = sigma2;
  a.temperature = 0.05;
  return cg::body::build_body(a);
}
}  // namespace

// A T > 0 statistical body under NVE (sigma^2 = 5e-4, velocities of T* ~ 0.01, 1000 steps of
// dt = 0.001, 3-point rule): total energy constant within 1e-6 relative (measured 1.2e-7;
// velocity Verlet's error is O(dt^2): 4.8e-7 at dt = 0.002). The cutoff 2.05 lies between the third and fourth
// neighbour shells (1.90, 2.19), farther than the quadrature points and thermal motion reach: lj/cut's energy jump at
// its cutoff would otherwise break the conservation (the body's family is fixed).
TEST(pdBodyModels, StatisticalThermalBodyConservesEnergy) {
  const Body b = thermal_body(5e-4, "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.05\n");
  ASSERT_NE(b.family[0].cov[0], 0.0);
  Options o;
  o.dt = 0.001;
  o.contact = false;
  auto sim = cg::pd::test::simulate(b, make_statistical(b, 3), o);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, std::sqrt(0.01));
  for (double& v : sim->v()) v = g(rng);
  const double E0 = sim->thermo().total;
  double dev = 0;
  for (int s = 0; s < 10; ++s) {
    sim->run(100);
    const ThermoRow t = sim->thermo();
    dev = std::max(dev, std::abs(t.total - E0));
    EXPECT_GT(t.kinetic, 0.0);
  }
  std::printf("NVE: |E - E0| <= %.3g of |E0| = %.6g\n", dev / std::abs(E0), E0);
  EXPECT_LT(dev, 1e-6 * std::abs(E0));
}

// The static response of T > 0 statistical bodies (atomistic, and homogenized with one node per
// cubic cell) to a homogeneous uniaxial strain: the engine's stress sigma_xx at F = diag(1 + e,
// 1, 1) equals (1/V0) dU/dF_xx of the body's own homogeneous_energy (central differences,
// truncation ~1e-10), and its slope d sigma_xx / de at e = 0 equals d^2U/dF_xx^2 / V0 (1e-6).
TEST(pdBodyModels, StatisticalStaticResponseIsTheHomogeneousEnergys) {
  const Body atoms = thermal_body();
  for (const Body& b : {atoms, homogenized(atoms)}) {
    const double V0 = b.box.volume();
    auto U = [&](double e) {
      Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
      F(0, 0) += e;
      return cg::body::homogeneous_energy(b, F);
    };
    auto sigma = [&](double e) {
      Options o;
      o.dt = 1e-3;
      o.contact = false;
      auto sim = cg::pd::test::simulate(b, make_statistical(b), o);
      sim->stretch_box({1 + e, 1, 1});
      return sim->thermo().stress[0];
    };
    const double e = 0.004, h = 1e-5;
    const double P = (U(e + h) - U(e - h)) / (2 * h) / V0;
    const double s = sigma(e);
    std::printf("%-12s sigma_xx(%g) %.12g vs dU/dF/V0 %.12g\n", b.kind.c_str(), e, s, P);
    EXPECT_NEAR(s, P, 1e-6 * std::abs(P)) << b.kind;
    const double C11 = cg::testing::second_derivative(U, 2e-3) / V0;
    const double slope = (sigma(1e-4) - sigma(-1e-4)) / 2e-4;
    EXPECT_NEAR(slope, C11, 1e-6 * C11) << b.kind;
  }
}
