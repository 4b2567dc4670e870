// Dynamics tests: NVE energy conservation, Langevin statistics (temperature, Maxwell-Boltzmann,
// equipartition, heat capacity), dispersion, NPH, checkpoint continuity. lj units (k_B = 1).
#include <gsl/gsl_cdf.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numeric>
#include <random>
#include <utility>

#include "cg/body/body.hpp"
#include "pd_util.hpp"
#include "support/testing.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::simulate;

namespace {

constexpr double kPi = 3.141592653589793;

struct Stats {
  double mean = 0, err = 0;  // block-average standard error
};

// Mean and its standard error from `nb` block averages (blocks much longer than the
// correlation time make the block means independent).
Stats block_stats(const std::vector<double>& x, int nb = 20) {
  Stats s;
  const std::size_t len = x.size() / static_cast<std::size_t>(nb);
  std::vector<double> m(static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b)
    m[static_cast<std::size_t>(b)] =
        std::accumulate(x.begin() + static_cast<long>(b * len), x.begin() + static_cast<long>((b + 1) * len), 0.0) /
        static_cast<double>(len);
  s.mean = std::accumulate(m.begin(), m.end(), 0.0) / nb;
  double v = 0;
  for (double q : m) v += (q - s.mean) * (q - s.mean);
  s.err = std::sqrt(v / (nb - 1) / nb);
  return s;
}

Body lj_block(int nx, int ny, int nz) { return block(nx, ny, nz, 1.0, 1.0, true, "lj"); }

// Runs 2n steps in one simulation and n + checkpoint + a fresh simulation restarted from it + n
// in others (make() builds identical ones); returns the uninterrupted and the restarted ones.
template <class Make>
std::pair<std::unique_ptr<Simulation>, std::unique_ptr<Simulation>> run_with_restart(Make make, int n,
                                                                                     const std::filesystem::path& ck) {
  auto a = make();
  a->setup();
  a->run(2 * n);
  auto b = make();
  b->setup();
  b->run(n);
  b->write_checkpoint(ck);
  auto c = make();
  c->read_checkpoint(ck);
  c->run(n);
  return {std::move(a), std::move(c)};
}

void expect_same_state(const Simulation& a, const Simulation& c) {
  EXPECT_EQ(a.step_count(), c.step_count());
  EXPECT_EQ(0, std::memcmp(a.x().data(), c.x().data(), a.x().size() * sizeof(double)));
  EXPECT_EQ(0, std::memcmp(a.v().data(), c.v().data(), a.v().size() * sizeof(double)));
  EXPECT_EQ(a.bonds().broken_flags(), c.bonds().broken_flags());
}

}  // namespace

// setup(true) sums the energies in its own force pass and thermo() then uses them: the same
// energy, virial and stress as thermo()'s own pass after setup(), and none of them stale once a
// node moves or bonds break (each change is > 1e-3 of the energy, the tolerance the round-off
// of the kernels' energy variants, ~1e-15 relative, is far below).
TEST(pdThermo, SetupPassEnergiesAreReusedUntilTheStateChanges) {
  Options o;
  o.contact = false;
  o.dt = 1e-3;
  auto make = [&] {
    Body b = lj_block(6, 6, 6);
    std::mt19937_64 rng(5);
    for (double& x : b.x) x += std::uniform_real_distribution<double>(-0.02, 0.02)(rng);
    return simulate(std::move(b), make_pmb(1.0, 1.5, Failure{}), o);
  };
  auto a = make(), b = make();
  a->setup(true);
  b->setup();
  auto expect_same = [&](const char* what) {
    const ThermoRow ta = a->thermo(), tb = b->thermo();
    EXPECT_NEAR(ta.potential, tb.potential, 1e-12 * std::abs(tb.potential)) << what;
    for (std::size_t c = 0; c < 6; ++c)
      EXPECT_NEAR(ta.stress[c], tb.stress[c], 1e-12 * std::abs(tb.stress[0])) << what << ", stress " << c;
    return tb.potential;
  };
  const double u0 = expect_same("after setup");
  ASSERT_GT(u0, 0.0);
  a->x()[3 * 40] += 0.05;
  b->x()[3 * 40] += 0.05;
  const double u1 = expect_same("after moving a node");
  EXPECT_GT(std::abs(u1 - u0), 1e-3 * u0);
  a->setup(true);
  b->setup();
  for (std::size_t k = 0; k < 100; ++k) {  // of ~2000
    a->bonds().set_broken(k);
    b->bonds().set_broken(k);
  }
  const double u2 = expect_same("after breaking a bond");
  EXPECT_GT(std::abs(u2 - u1), 1e-3 * u1);
}

// NVE: velocity Verlet is symplectic, so the total energy shows bounded O((omega dt)^2)
// fluctuations and no drift. Over 1e4 steps at dt = 0.005 of the stable step (fluctuations
// ~ (omega_max dt)^2/24 ~ 4e-6), the drift (least-squares slope x duration) must be below 1e-6
// of the total energy, and the largest deviation below 1e-5.
TEST(pdNve, EnergyDrift) {
  for (const std::string name : {"pmb", "lps"}) {
    auto m = name == "pmb" ? make_pmb(1.0, 1.5, Failure{}) : make_lps(0.2, 0.1, 1.5, Failure{});
    Options o;
    o.dt = 1.0;
    auto probe = simulate(lj_block(6, 6, 6),
                          name == "pmb" ? make_pmb(1.0, 1.5, Failure{}) : make_lps(0.2, 0.1, 1.5, Failure{}), o);
    o.dt = 0.005 * probe->stable_dt();
    auto sim = simulate(lj_block(6, 6, 6), std::move(m), o);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0, 0.05);
    for (auto& v : sim->v()) v = g(rng);
    sim->setup();
    std::vector<double> t, e;
    for (int s = 0; s <= 10000; ++s) {
      if (s % 20 == 0) {
        const auto th = sim->thermo();
        t.push_back(th.time);
        e.push_back(th.total);
      }
      if (s < 10000) sim->step();
    }
    const double tm = std::accumulate(t.begin(), t.end(), 0.0) / static_cast<double>(t.size());
    const double em = std::accumulate(e.begin(), e.end(), 0.0) / static_cast<double>(e.size());
    double sxy = 0, sxx = 0, dev = 0;
    for (std::size_t k = 0; k < t.size(); ++k) {
      sxy += (t[k] - tm) * (e[k] - em);
      sxx += (t[k] - tm) * (t[k] - tm);
      dev = std::max(dev, std::abs(e[k] - e[0]));
    }
    const double drift = std::abs(sxy / sxx) * (t.back() - t.front());
    EXPECT_LT(drift, 1e-6 * std::abs(em)) << name;
    EXPECT_LT(dev, 1e-5 * std::abs(em)) << name;
    RecordProperty("drift_" + name, std::to_string(drift / std::abs(em)));
    EXPECT_GT(em, 0.0);
  }
}

// Langevin on a linear (harmonic) periodic PD body, N = 216 nodes, 3 translational zero modes:
//  - mean temperature within 1% of the target (statistical error ~0.2%, time-step bias
//    ~dt/(2 tau) = 0.5%);
//  - velocities v sqrt(m/kT) pass a Kolmogorov-Smirnov test against N(0,1) at the 1% level
//    (frames 5 tau apart, so independent);
//  - KE = 3N kT/2 and PE = (3N-3) kT/2 within 4 standard errors (block averages) and 1.5%;
//  - heat capacity <dE^2>/(k_B T^2) = (3N - 3/2) k_B (i.e. 3N k_B less the zero modes' PE)
//    within 4 standard errors of the block estimates, that error below 6% of the value.
TEST(pdLangevin, TemperatureMaxwellBoltzmannHeatCapacity) {
  Options o;
  o.dt = 0.01;
  o.ensemble = "langevin";
  o.temperature = 1.0;
  o.tau = 1.0;
  o.seed = 42;
  o.contact = false;
  auto sim = simulate(lj_block(6, 6, 6), make_linear_pmb(1.0, 1.5), o);
  ASSERT_LT(o.dt, 0.2 * sim->stable_dt());
  const double N = static_cast<double>(sim->size());
  sim->setup();
  sim->run(2000);  // equilibrate (20 tau)
  std::vector<double> T, KE, PE, E;
  std::vector<double> z;  // standardized velocity components
  const int steps = 120000;
  for (int s = 1; s <= steps; ++s) {
    sim->step();
    if (s % 10 == 0) {
      const auto th = sim->thermo();
      T.push_back(th.temperature);
      KE.push_back(th.kinetic);
      PE.push_back(th.potential);
      E.push_back(th.total);
    }
    if (s % 500 == 0)
      for (std::size_t i = 0; i < sim->size(); ++i)
        for (int d = 0; d < 3; ++d) z.push_back(sim->v()[3 * i + d] * std::sqrt(sim->body().mass[i] / o.temperature));
  }
  const Stats t = block_stats(T);
  EXPECT_NEAR(t.mean, 1.0, 0.01) << "mean T " << t.mean << " +- " << t.err;
  const Stats ke = block_stats(KE), pe = block_stats(PE);
  const double ke_x = 1.5 * N, pe_x = 0.5 * (3 * N - 3);
  EXPECT_LT(std::abs(ke.mean - ke_x), std::max(4 * ke.err, 0.0)) << ke.mean << " vs " << ke_x << " +- " << ke.err;
  EXPECT_LT(std::abs(ke.mean / ke_x - 1), 0.015);
  EXPECT_LT(std::abs(pe.mean - pe_x), 4 * pe.err + 0.005 * pe_x) << pe.mean << " vs " << pe_x << " +- " << pe.err;
  EXPECT_LT(std::abs(pe.mean / pe_x - 1), 0.015);
  // Heat capacity from block variances of E.
  const int nb = 20;
  const std::size_t len = E.size() / nb;
  std::vector<double> cb;
  for (int b = 0; b < nb; ++b) {
    const auto first = E.begin() + static_cast<long>(b * len), last = first + static_cast<long>(len);
    const double m = std::accumulate(first, last, 0.0) / static_cast<double>(len);
    double v = 0;
    for (auto it = first; it != last; ++it) v += (*it - m) * (*it - m);
    cb.push_back(v / static_cast<double>(len - 1) / (o.temperature * o.temperature));
  }
  const Stats C = block_stats(cb, nb);
  const double C_x = 3 * N - 1.5;
  EXPECT_LT(std::abs(C.mean - C_x), 4 * C.err) << "C = " << C.mean << " +- " << C.err << " expected " << C_x;
  // The error bar itself is bounded (measured 4.0% of C_x): 4 of them stay within 24%, so a heat
  // capacity off by a quarter (a wrong zero-mode count is 0.2%, a thermostat at the wrong T 2x) fails.
  EXPECT_LT(C.err, 0.06 * C_x) << "the block error of C is too large for the check to mean anything";
  ::testing::Test::RecordProperty("heat_capacity", std::to_string(C.mean) + " +- " + std::to_string(C.err));
  // Kolmogorov-Smirnov against the standard normal.
  std::sort(z.begin(), z.end());
  double D = 0;
  const double n = static_cast<double>(z.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    const double F = gsl_cdf_ugaussian_P(z[k]);
    D = std::max({D, std::abs(F - static_cast<double>(k) / n), std::abs(static_cast<double>(k + 1) / n - F)});
  }
  EXPECT_LT(D * std::sqrt(n), 1.628) << "KS D = " << D << " with n = " << n;  // alpha = 0.01
}

// Dispersion measured from a run: a standing longitudinal wave u_x = A sin(k x) in a periodic
// linear body oscillates at rho omega^2 = sum_j (c/|xi|) V_j beta_j (xi_x/|xi|)^2 (1 - cos k xi_x),
// the discrete form of (1/rho) int C(xi)(1 - cos k.xi) dV. The frequency is measured from the
// zero crossings of the mode amplitude; tolerance 1e-3 (velocity Verlet's frequency error is
// (omega dt)^2/24 ~ 1e-5 here). The nonlinear PMB at small amplitude (1e-6) must agree too.
TEST(pdDispersion, StandingWaveFrequency) {
  for (const std::string name : {"linear", "pmb"})
    for (int mode : {1, 5}) {
      Options o;
      o.dt = 0.02;
      o.contact = false;
      const int nx = 24;
      auto sim =
          simulate(lj_block(nx, 4, 4), name == "pmb" ? make_pmb(1.0, 1.5, Failure{}) : make_linear_pmb(1.0, 1.5), o);
      const double k = 2 * kPi * mode / nx, A = name == "pmb" ? 1e-6 : 1e-2;
      const auto& x0 = sim->body().x;
      double w2 = 0;
      {
        const auto& b = sim->bonds();
        const std::size_t i = 0;
        for (auto q = static_cast<std::size_t>(b.offsets[i]); q < static_cast<std::size_t>(b.offsets[i + 1]); ++q) {
          const auto j = static_cast<std::size_t>(b.partner[q]);
          double dx = x0[3 * j] - x0[3 * i];
          dx -= nx * std::round(dx / nx);
          const double r0 = b.length(q);
          w2 += (1.0 / r0) * 1.0 * partial_volume_scale(r0, 1.5, 0.5) * (dx / r0) * (dx / r0) * (1 - std::cos(k * dx));
        }
      }
      const double omega = std::sqrt(w2);
      for (std::size_t i = 0; i < sim->size(); ++i) sim->x()[3 * i] = x0[3 * i] + A * std::sin(k * x0[3 * i]);
      auto amp = [&] {
        double p = 0, q = 0;
        for (std::size_t i = 0; i < sim->size(); ++i) {
          const double s = std::sin(k * x0[3 * i]);
          p += (sim->x()[3 * i] - x0[3 * i]) * s;
          q += s * s;
        }
        return p / q / A;
      };
      sim->setup();
      std::vector<double> crossings;
      double prev = amp();
      const int steps = static_cast<int>(std::ceil(6 * kPi / omega / o.dt));
      for (int s = 1; s <= steps; ++s) {
        sim->step();
        const double cur = amp();
        if ((prev > 0) != (cur > 0)) crossings.push_back(sim->time() - o.dt * cur / (cur - prev));
        prev = cur;
      }
      ASSERT_GE(crossings.size(), 3u);
      const double period = 2 * (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
      const double measured = 2 * kPi / period;
      EXPECT_NEAR(measured / omega, 1.0, 1e-3) << name << " mode " << mode << ": " << measured << " vs " << omega;
    }
}

// PMB long-wave speed in a bar (the 1D peridynamic bar of Weckner & Abeyaratne): a chain of
// nodes of spacing a and volume V = A a (A = a^2) with PMB micromodulus c is, for small
// longitudinal displacements, rho u_tt = int_{-delta}^{delta} (c A / |xi|) (u(x+xi) - u(x)) dxi,
// whose long waves travel at sqrt(E/rho) with E = (1/2) int C xi^2 dxi = c A delta^2 / 2.
// A Gaussian displacement pulse (width w = 20 a >> delta, strain 5e-6) splits into two pulses;
// the right one's peak is tracked (parabolic interpolation of the three largest samples) and
// its speed is the least-squares slope of peak position against time. It must be sqrt(E/rho)
// within 1% (the bound). Sharper: the bar's dispersion omega = c_0 kappa (1 - (kappa
// delta)^2/48) makes a Gaussian's peak travel at c_0 (1 - delta^2/(16 w^2)) (from
// u_t + c_0 u_x + c_0 delta^2/48 u_xxx = 0 at the peak), 1.4e-3 and 3.9e-3 below c_0 here; the
// measured speed must match that within 5e-4 (what is left is the lattice sum's O(kappa^4)
// term, ~1.5e-4 for delta = 3a, and the peak fit).
TEST(pdBar, PmbLongWaveSpeedIsSqrtEOverRho) {
  for (const double delta : {3.0001, 5.0001}) {
    const int nx = 1400;
    const double c = 2.0, rho = 1.5, A = 1.0, w = 20.0, amp = 1e-4;
    Body b = block(nx, 1, 1, 1.0, rho, false, "lj");
    const double xc = 0.5 * nx;
    Options o;
    o.dt = 0.1;
    auto sim = simulate(b, make_pmb(c, delta, Failure{}), o);
    ASSERT_LT(o.dt, sim->stable_dt());
    for (std::size_t i = 0; i < sim->size(); ++i) {
      const double x0 = sim->body().x[3 * i];
      sim->x()[3 * i] = x0 + amp * std::exp(-(x0 - xc) * (x0 - xc) / (2 * w * w));
    }
    const double E = c * A * delta * delta / 2;
    const double expected = std::sqrt(E / rho);
    // node index by position (the body is Morton-sorted)
    std::vector<std::size_t> at(static_cast<std::size_t>(nx));
    for (std::size_t i = 0; i < sim->size(); ++i) at[static_cast<std::size_t>(std::floor(sim->body().x[3 * i]))] = i;
    auto peak = [&] {
      std::size_t best = static_cast<std::size_t>(xc) + 1;
      double ub = -1;
      for (std::size_t k = static_cast<std::size_t>(xc) + 1; k + 1 < static_cast<std::size_t>(nx); ++k) {
        const std::size_t i = at[k];
        const double u = sim->x()[3 * i] - sim->body().x[3 * i];
        if (u > ub) {
          ub = u;
          best = k;
        }
      }
      auto u = [&](std::size_t k) { return sim->x()[3 * at[k]] - sim->body().x[3 * at[k]]; };
      const double um = u(best - 1), u0 = u(best), up = u(best + 1);
      return static_cast<double>(best) + 0.5 + 0.5 * (um - up) / (um - 2 * u0 + up);
    };
    sim->setup();
    std::vector<double> tt, xx;
    const double t_end = 0.4 * nx / expected;  // the pulse stays well inside the chain
    while (sim->time() < t_end) {
      sim->step();
      if (sim->time() > 8 * w / expected && sim->step_count() % 50 == 0) {
        tt.push_back(sim->time());
        xx.push_back(peak());
      }
    }
    ASSERT_GE(tt.size(), 10u);
    const double tm = std::accumulate(tt.begin(), tt.end(), 0.0) / static_cast<double>(tt.size());
    const double xm = std::accumulate(xx.begin(), xx.end(), 0.0) / static_cast<double>(xx.size());
    double sxy = 0, sxx = 0;
    for (std::size_t k = 0; k < tt.size(); ++k) {
      sxy += (tt[k] - tm) * (xx[k] - xm);
      sxx += (tt[k] - tm) * (tt[k] - tm);
    }
    const double speed = sxy / sxx;
    const double dispersed = expected * (1 - delta * delta / (16 * w * w));
    EXPECT_NEAR(speed / expected, 1.0, 0.01)
        << "delta " << delta << ": measured " << speed << ", sqrt(E/rho) " << expected;
    EXPECT_NEAR(speed / dispersed, 1.0, 5e-4)
        << "delta " << delta << ": measured " << speed << ", with dispersion " << dispersed;
    std::printf(
        "bar delta = %.4f: pulse speed %.6f, sqrt(E/rho) %.6f (%+.2e), with the pulse's dispersion %.6f (%+.2e)\n",
        delta, speed, expected, speed / expected - 1, dispersed, speed / dispersed - 1);
  }
}

namespace {

// The bulk modulus of a periodic body from its elastic constants, independently of the barostat:
// T = 0 potential energies of homogeneous strains applied to box and nodes (Simulation::
// stretch_box), central differences C11 = (E(+e) + E(-e) - 2 E(0)) / (V e^2) and
// C12 = (E(++) - E(+-) - E(-+) + E(--)) / (4 V e^2), K = (C11 + 2 C12) / 3 (cubic symmetry).
// For the linear model the energy is exactly quadratic in the strain: exact to round-off.
template <class Make>
double bulk_modulus(Make make, double e = 1e-3) {
  auto energy = [&](double ex, double ey) {
    auto sim = make();
    sim->stretch_box({1 + ex, 1 + ey, 1.0});
    sim->setup();
    return sim->thermo().potential;
  };
  const double V = make()->box().volume();
  const double c11 = (energy(e, 0) + energy(-e, 0) - 2 * energy(0, 0)) / (V * e * e);
  const double c12 = (energy(e, e) - energy(e, -e) - energy(-e, e) + energy(-e, -e)) / (4 * V * e * e);
  return (c11 + 2 * c12) / 3;
}

// An n x n x n periodic simple-cubic body of the linear (harmonic) bond model, c = 1, horizon 1.5.
std::unique_ptr<Simulation> linear_body(Options o, int n = 6) {
  return simulate(lj_block(n, n, n), make_linear_pmb(1.0, 1.5), std::move(o));
}

}  // namespace

// NPH at T = 0 from rest: a homogeneous dilation keeps the nodes on the scaled lattice, so the
// box oscillates about the volume where the body's static pressure equals the target. For the
// linear model U = (9/2) K V0 eps^2 (V = V0 e^(3 eps)) gives P(eps) = -3 K eps e^(-3 eps) = P0;
// K from the elastic constants (bulk_modulus, not the barostat). The time average of V over ~40
// oscillations equals V0 e^(3 eps_eq) up to the unfinished last period and O(eps^2) anharmonicity:
// tolerance 1% of the compression V0 - V_eq (a pressure off by 1% of P0 would miss it).
TEST(pdNph, OscillatesAboutTheVolumeOfTheTargetPressure) {
  Options o;
  o.dt = 0.02;
  o.ensemble = "nph";
  o.pressure = 0.005;
  o.piston_mass = 200.0;
  o.contact = false;
  const double K = bulk_modulus([] {
    Options q;
    q.dt = 0.02;
    q.contact = false;
    return linear_body(q);
  });
  auto sim = linear_body(o);
  sim->setup();
  const double V0 = sim->box().volume();
  double eps = 0;  // Newton on -3 K eps e^(-3 eps) = P0
  for (int k = 0; k < 50; ++k)
    eps -= (-3 * K * eps * std::exp(-3 * eps) - o.pressure) / (-3 * K * std::exp(-3 * eps) * (1 - 3 * eps));
  const double Veq = V0 * std::exp(3 * eps);
  // Oscillation period 2 pi sqrt(W / (9 V K)).
  const double period = 2 * kPi * std::sqrt(o.piston_mass / (9 * V0 * K));
  const int steps = static_cast<int>(40 * period / o.dt);
  double vsum = 0, vmin = V0;
  for (int s = 1; s <= steps; ++s) {
    sim->step();
    vsum += sim->box().volume();
    vmin = std::min(vmin, sim->box().volume());
  }
  const double Vmean = vsum / steps;
  EXPECT_LT(vmin, Veq - 0.5 * (V0 - Veq)) << "the box did not oscillate";
  EXPECT_NEAR(Vmean, Veq, 0.01 * (V0 - Veq)) << "K = " << K << ", V0 = " << V0 << ", compression " << V0 - Veq;
  std::printf("NPH T=0: K = %.6f, V_eq = %.6f (V0 %.1f), mean V = %.6f (%+.2e of the compression)\n", K, Veq, V0, Vmean,
              (Vmean - Veq) / (V0 - Veq));
}

// NPH at T > 0 (Maxwell velocities at kT = 0.02, a nonlinear PMB body): the extended system's
// energy KE + PE + 1/2 W eps'^2 + P0 V (ThermoRow::total + barostat_energy) is conserved. At
// dt = 0.005 of the stable step velocity Verlet's bounded error is ~(omega dt)^2/24 ~ 4e-6 of
// the vibrational energy; tolerance 1e-5 of the conserved quantity over 20000 steps, with the
// box moving (the piston exchanges > 1e-3 of it with the nodes, so a piston term or a pressure
// left out of the bookkeeping would show).
TEST(pdNph, ConservedQuantityAtFiniteTemperature) {
  Options o;
  o.ensemble = "nph";
  o.pressure = 0.002;
  o.piston_mass = 50.0;
  o.contact = false;
  o.dt = 1.0;
  const double dtc = simulate(lj_block(6, 6, 6), make_pmb(1.0, 1.5, Failure{}), o)->stable_dt();
  o.dt = 0.005 * dtc;
  auto sim = simulate(lj_block(6, 6, 6), make_pmb(1.0, 1.5, Failure{}), o);
  std::mt19937_64 rng(17);
  for (std::size_t i = 0; i < sim->size(); ++i)
    for (int d = 0; d < 3; ++d)
      sim->v()[3 * i + d] = std::normal_distribution<double>(0, std::sqrt(0.02 / sim->body().mass[i]))(rng);
  sim->setup();
  const auto t0 = sim->thermo();
  const double H0 = t0.total + t0.barostat_energy;
  double dev = 0, exchanged = 0, vmin = t0.volume, vmax = t0.volume;
  for (int s = 1; s <= 20000; ++s) {
    sim->step();
    if (s % 10) continue;
    const auto t = sim->thermo();
    dev = std::max(dev, std::abs(t.total + t.barostat_energy - H0));
    exchanged = std::max(exchanged, std::abs(t.barostat_energy - t0.barostat_energy));
    vmin = std::min(vmin, t.volume);
    vmax = std::max(vmax, t.volume);
  }
  EXPECT_LT(dev, 1e-5 * std::abs(H0)) << "H0 = " << H0;
  EXPECT_GT(exchanged, 1e-3 * std::abs(H0))
      << "the barostat exchanged too little energy for the test to see a bookkeeping error";
  RecordProperty("nph_conservation", std::to_string(dev / std::abs(H0)));
  std::printf("NPH kT=0.02: max |H - H0| / H0 = %.2e over 20000 steps (dt = %.4g, volume %.4f..%.4f)\n",
              dev / std::abs(H0), o.dt, vmin, vmax);
}

namespace {

// The fcc LJ crystal (lj/cut 2.5, lj units) of n^3 cubic cells at T = 0, lattice constant
// 1.5496 (near zero pressure), as a statistical body (cg-body's build_body: per directed bond
// the pair terms' reference force f0 and stiffness C).
Body fcc_lj_body(int n) {
  constexpr double a = 1.5496;
  cg::body::AtomSet s;
  s.units = "lj";
  s.box.len = {n * a, n * a, n * a};
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis)
          s.mean.insert(s.mean.end(), {(i + b[0] + 0.25) * a, (j + b[1] + 0.25) * a, (k + b[2] + 0.25) * a});
  s.covariance.assign(3 * s.mean.size(), 0.0);
  s.mass.assign(s.mean.size() / 3, 1.0);
  s.species.assign(s.mass.size(), 1);
  s.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  return cg::body::build_body(s);
}

}  // namespace

// NPH at T > 0 on a linear PD body: model linear_tensor (bond forces f0 + C eta, the body's
// linearized bonds) on the fcc LJ crystal's statistical body, Maxwell velocities at kT = 0.05.
// The extended system's energy H = KE + PE + 1/2 W eps'^2 + P0 V is conserved; the PE and the
// virial are those of the bonds' own f0 and C (the crystal's pre-stress included), so a virial
// inconsistent with the energy's strain derivative drives H. At dt = 0.005 of the stable step
// velocity Verlet's bounded error is ~(omega dt)^2/24 ~ 1e-6 of the vibrational energy;
// tolerance 1e-5 of H0 over 20000 steps. P0 V is kept below the kinetic energy (H0 is not
// dominated by a constant), and the piston must exchange > 1e-3 of H0 with the nodes.
TEST(pdNph, LinearTensorBodyConservedQuantityAtFiniteTemperature) {
  const Body body = fcc_lj_body(3);
  Options o;
  o.ensemble = "nph";
  o.pressure = 0.01;
  o.piston_mass = 20.0;
  o.contact = false;
  o.dt = 1.0;
  auto sim = simulate(body, make_linear_tensor(Failure{}, body), o);
  sim->set_time_step(0.005 * sim->stable_dt());
  const double kT = 0.05;
  std::mt19937_64 rng(23);
  for (std::size_t i = 0; i < sim->size(); ++i)
    for (int d = 0; d < 3; ++d)
      sim->v()[3 * i + d] = std::normal_distribution<double>(0, std::sqrt(kT / sim->body().mass[i]))(rng);
  sim->setup();
  const auto t0 = sim->thermo();
  const double H0 = t0.total + t0.barostat_energy;
  ASSERT_LT(o.pressure * t0.volume, t0.kinetic) << "P0 V would dominate H0";
  double dev = 0, exchanged = 0, vmin = t0.volume, vmax = t0.volume;
  for (int s = 1; s <= 20000; ++s) {
    sim->step();
    if (s % 10) continue;
    const auto t = sim->thermo();
    dev = std::max(dev, std::abs(t.total + t.barostat_energy - H0));
    exchanged = std::max(exchanged, std::abs(t.barostat_energy - t0.barostat_energy));
    vmin = std::min(vmin, t.volume);
    vmax = std::max(vmax, t.volume);
  }
  EXPECT_LT(dev, 1e-5 * std::abs(H0)) << "H0 = " << H0;
  EXPECT_GT(exchanged, 1e-3 * std::abs(H0))
      << "the barostat exchanged too little energy for the test to see a bookkeeping error";
  RecordProperty("nph_linear_tensor_conservation", std::to_string(dev / std::abs(H0)));
  std::printf(
      "NPH linear_tensor fcc kT=%.2f: max |H - H0| / H0 = %.2e over 20000 steps (H0 %.4f, KE0 %.4f, "
      "exchanged %.2e of H0, volume %.4f..%.4f)\n",
      kT, dev / std::abs(H0), H0, t0.kinetic, exchanged / std::abs(H0), vmin, vmax);
}

// NPT = NPH + Langevin on a linear (harmonic) 4x4x4 body at kT = 0.01, P0 = 0.01, K from the
// elastic constants (bulk_modulus, computed without the barostat). The barostat's coordinate is
// eps (V = V0 e^(3 eps)), sampled with the weight e^(-(E + P0 V)/kT) d eps = ... dV / (3 V), so
// integrating d/dV of that weight by parts gives <P_inst> = P0 + kT <1/V> exactly (1.6% of P0
// here), and <dV^2> = kT <V> / K up to O(kT / (K V)) ~ 2e-4. The harmonic body's frequencies do
// not depend on the volume, so its isothermal K equals the static one. Each within 4 block
// standard errors (seeded), the errors themselves bounded: the mean pressure's below 0.5% of
// P0 (a barostat that held P0 itself, or missed the kinetic term, fails), the fluctuation's
// below 6% (an error of 25% in K, the piston force or the temperature fails).
TEST(pdNpt, MeanPressureAndVolumeFluctuation) {
  Options o;
  o.dt = 0.02;
  o.ensemble = "npt";
  o.temperature = 0.01;
  o.tau = 0.1;
  o.seed = 2024;
  o.pressure = 0.01;
  o.piston_mass = 20.0;
  o.contact = false;
  const double K = bulk_modulus([] {
    Options q;
    q.dt = 0.02;
    q.contact = false;
    return linear_body(q, 4);
  });
  auto sim = linear_body(o, 4);
  ASSERT_LT(o.dt, 0.2 * sim->stable_dt());
  sim->setup();
  sim->run(5000);  // equilibrate (1000 tau)
  std::vector<double> P, V, invV;
  const int steps = 1000000;
  for (int s = 1; s <= steps; ++s) {
    sim->step();
    if (s % 10 == 0) {
      const auto t = sim->thermo();
      P.push_back(t.pressure);
      V.push_back(t.volume);
      invV.push_back(1 / t.volume);
    }
  }
  const Stats p = block_stats(P), vm = block_stats(V), iv = block_stats(invV);
  const int nb = 20;
  const std::size_t len = V.size() / nb;
  std::vector<double> var;
  for (int b = 0; b < nb; ++b) {
    const auto first = V.begin() + static_cast<long>(b * len), last = first + static_cast<long>(len);
    const double m = std::accumulate(first, last, 0.0) / static_cast<double>(len);
    double q = 0;
    for (auto it = first; it != last; ++it) q += (*it - m) * (*it - m);
    var.push_back(q / static_cast<double>(len - 1));
  }
  const Stats dv2 = block_stats(var, nb);
  const double expected = o.temperature * vm.mean / K, p_expected = o.pressure + o.temperature * iv.mean;
  EXPECT_LT(std::abs(p.mean - p_expected), 4 * p.err)
      << "mean P " << p.mean << " +- " << p.err << ", P0 + kT<1/V> " << p_expected;
  EXPECT_LT(p.err, 0.005 * o.pressure);
  EXPECT_LT(std::abs(dv2.mean - expected), 4 * dv2.err)
      << "<dV^2> " << dv2.mean << " +- " << dv2.err << ", kT<V>/K " << expected;
  EXPECT_LT(dv2.err, 0.06 * expected);  // measured 5.4%
  std::printf(
      "NPT: K = %.5f, <P> = %.6f +- %.6f (P0 + kT<1/V> = %.6f), <dV^2> = %.5f +- %.5f, kT <V>/K = %.5f (%+.2f sigma)\n",
      K, p.mean, p.err, p_expected, dv2.mean, dv2.err, expected, (dv2.mean - expected) / dv2.err);
}

// Checkpoint / restart: a run of 2n steps and a run of n steps + checkpoint + fresh simulation
// restarted from it + n steps give bitwise identical positions, velocities and broken bonds
// (Langevin noise is counter-based; contact candidate rows are sorted; same thread count).
TEST(pdCheckpoint, BitwiseContinuation) {
  cg::testing::TempDir dir;
  auto make = [] {
    Options o;
    o.dt = 0.02;
    o.ensemble = "langevin";
    o.temperature = 0.02;
    o.tau = 0.5;
    o.seed = 7;
    o.indenter.enabled = true;
    o.indenter.center = {4.0, 4.0, 10.0};
    o.indenter.velocity = {0, 0, -1.0};
    o.indenter.radius = 3.0;
    o.indenter.k = 5.0;
    Failure f;
    f.s00 = 0.02;
    f.alpha = 0.25;
    return simulate(block(8, 8, 8, 1.0, 1.0, false, "lj"), make_pmb(1.0, 2.0, f), o);
  };
  const auto [a, c] = run_with_restart(make, 200, dir / "ck.h5");
  EXPECT_GT(a->bonds().broken_count(), 0u);
  expect_same_state(*a, *c);
}

// NPH checkpoint: the barostat state (box and strain rate) is part of the checkpoint, so an NPH
// run restarted half way is bitwise identical to the uninterrupted run (same thread count).
TEST(pdCheckpoint, NphBitwiseContinuation) {
  cg::testing::TempDir dir;
  auto make = [] {
    Options o;
    o.dt = 0.02;
    o.ensemble = "nph";
    o.pressure = 0.01;
    o.piston_mass = 5e3;
    return simulate(lj_block(6, 6, 6), make_pmb(1.0, 1.5, Failure{}), o);
  };
  const auto [a, c] = run_with_restart(make, 300, dir / "ck.h5");
  EXPECT_NE(a->box().len[0], 6.0);  // the box did move
  for (std::size_t d = 0; d < 3; ++d) EXPECT_EQ(a->box().len[d], c->box().len[d]);
  expect_same_state(*a, *c);
}
