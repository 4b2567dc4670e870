// The pipeline through the tools, as the workflows run it: cg-md -> cg-density -> cg-body ->
// cg-homogenize -> cg-rescale (-> cg-pd), on the 1D harmonic chain and on fcc Lennard-Jones.
// Each output body keeps what the theory says it keeps (docs/theory.md §4-5): total mass, and under
// rescaling the elastic constants and long-wave sound speeds.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <Eigen/Dense>

#include "cg/core/config.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"

using cg::testing::run;
using cg::testing::TempDir;

namespace {

std::string bin(const std::string& t) { return cg::testing::tool(t).string(); }

double total_mass(const std::filesystem::path& body) {
  auto f = cg::h5::File::open_read(body);
  double m = 0;
  for (double x : f.root().read<double>("nodes/mass")) m += x;
  return m;
}

void must(const std::string& cmd) {
  const auto r = run(cmd);
  ASSERT_EQ(r.status, 0) << cmd << "\n" << r.err;
}

// T = 0 elastic constants of the perfect fcc LJ crystal (epsilon = sigma = 1, lj/cut at rc,
// lattice constant a), independent of cg-body and cg-rescale: the energy per atom
// e(F) = 1/2 sum_R phi(|F R|) over the lattice vectors R, C = (1/v) d^2 e / d eps^2 with
// F = I + eps (v = a^3/4 per atom) by central differences (step 1e-4: truncation ~1e-8, round-off
// ~1e-8 relative), the bulk modulus from a uniform dilation F = (1 + eps) I: K = e'' / (9 v).
struct LatticeConstants {
  double C11, C12, C44, K;
};
LatticeConstants fcc_lj_lattice_sum(double a, double rc) {
  std::vector<Eigen::Vector3d> R;
  const int n = static_cast<int>(std::ceil(rc / a)) + 2;
  const Eigen::Vector3d basis[4] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k)
        for (const auto& b : basis) {
          const Eigen::Vector3d r = a * (Eigen::Vector3d(i, j, k) + b);
          if (r.norm() > 1e-9 && r.norm() < rc + 0.2) R.push_back(r);
        }
  auto e = [&](const Eigen::Matrix3d& F) {
    double s = 0;
    for (const auto& r : R) {
      const double d = (F * r).norm();
      if (d < rc) s += 4 * (std::pow(d, -12) - std::pow(d, -6));
    }
    return 0.5 * s;
  };
  const double h = 1e-4, v = a * a * a / 4;
  auto F = [](double xx, double yy, double xy) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    m(0, 0) += xx;
    m(1, 1) += yy;
    m(0, 1) = m(1, 0) = xy / 2;
    return m;
  };
  const double e0 = e(F(0, 0, 0));
  LatticeConstants c{};
  c.C11 = (e(F(h, 0, 0)) - 2 * e0 + e(F(-h, 0, 0))) / (h * h * v);
  c.C12 = (e(F(h, h, 0)) - e(F(h, -h, 0)) - e(F(-h, h, 0)) + e(F(-h, -h, 0))) / (4 * h * h * v);
  c.C44 = (e(F(0, 0, h)) - 2 * e0 + e(F(0, 0, -h))) / (h * h * v);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  c.K = (e((1 + h) * I) - 2 * e0 + e((1 - h) * I)) / (h * h * 9 * v);
  return c;
}

}  // namespace

// Harmonic chain, mu = M = h = 1, T = 0.005: the long-wave speed of the coarse body equals the
// chain's h sqrt(mu/M) = 1 up to the thermal softening of the averaged springs (O(kT/mu) = 0.5%:
// tolerance 1%), and is identical (1e-10) at two rescaled horizons; mass is kept exactly.
TEST(Pipeline, ChainKeepsMassAndSoundSpeedThroughEveryStage) {
  TempDir d;
  const auto p = d.path().string() + "/";
  d.write("md.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [64]
[potential]
style = "harmonic"
spring = 1.0
[run]
temperature = 0.005
ensemble = "langevin"
timestep = 0.01
damping = 1.0
equilibration_steps = 1000
production_steps = 4000
sample_every = 20
seed = 31337
)");
  must(bin("cg-md") + " -q -c " + p + "md.toml -o " + p + "traj.h5");
  must(bin("cg-density") + " " + p + "traj.h5 -q --set kernel.type=quartic_bar --set kernel.radius=2.0 -o " + p +
       "density.h5");
  must(bin("cg-body") + " " + p + "density.h5 --trajectory " + p + "traj.h5 -q -o " + p + "body.h5");
  must(bin("cg-homogenize") + " " + p + "body.h5 -q --set spacing=2.0 -o " + p + "hom.h5");
  must(bin("cg-rescale") + " " + p + "hom.h5 -q --set horizon=8.0 --parameters " + p + "p8.toml -o " + p + "r8.h5");
  must(bin("cg-rescale") + " " + p + "hom.h5 -q --set horizon=16.0 --parameters " + p + "p16.toml -o " + p + "r16.h5");

  for (const auto* f : {"body.h5", "hom.h5", "r8.h5", "r16.h5"}) EXPECT_NEAR(total_mass(d / f), 64.0, 1e-12 * 64) << f;
  const auto p8 = cg::Config::from_file(d / "p8.toml"), p16 = cg::Config::from_file(d / "p16.toml");
  const double c8 = p8.get_double("sound_speed_longitudinal_x"), c16 = p16.get_double("sound_speed_longitudinal_x");
  EXPECT_NEAR(c8, c16, 1e-10 * c8);
  EXPECT_NEAR(c8, 1.0, 0.01);
  EXPECT_NEAR(p8.get_double("EA"), p16.get_double("EA"), 1e-10);
  // PMB micromodulus for the same E: c = 2E/(A delta^2) scales as 1/delta^2.
  EXPECT_NEAR(p8.get_double("pmb_c") / p16.get_double("pmb_c"), 4.0, 1e-10);
}

// fcc LJ at T* = 0.01: C11, C12, C44, K of the coarse body are the same at two horizons (1e-10),
// within 2% of the T = 0 values of the perfect crystal computed here by lattice sums (K from a
// uniform dilation, not from C11 and C12), mass is kept, and cg-pd runs the rescaled body.
TEST(Pipeline, FccLjKeepsElasticConstantsUnderRescalingAndRunsInCgPd) {
  TempDir d;
  const auto p = d.path().string() + "/";
  const std::string md = cg::testing::read_text(cg::testing::source_dir() / "workflows/fcc-lj/md.toml");
  d.write("md.toml", md);
  must(bin("cg-md") + " -q -c " + p + "md.toml --set run.equilibration_steps=500 --set run.production_steps=1000 -o " +
       p + "traj.h5");
  must(bin("cg-density") + " " + p + "traj.h5 -q --set kernel.radius=1.5 -o " + p + "density.h5");
  must(bin("cg-body") + " " + p + "density.h5 -q -o " + p + "body.h5");
  must(bin("cg-homogenize") + " " + p + "body.h5 -q --set spacing=1.5496 -o " + p + "hom.h5");
  must(bin("cg-rescale") + " " + p + "hom.h5 -q --set horizon=2.5 --parameters " + p + "a.toml -o " + p + "ra.h5");
  must(bin("cg-rescale") + " " + p + "hom.h5 -q --set horizon=3.0 --parameters " + p + "b.toml -o " + p + "rb.h5");
  const double mass = 256.0;
  for (const auto* f : {"body.h5", "hom.h5", "ra.h5", "rb.h5"}) EXPECT_NEAR(total_mass(d / f), mass, 1e-12 * mass) << f;
  const auto a = cg::Config::from_file(d / "a.toml"), b = cg::Config::from_file(d / "b.toml");
  for (const auto* k : {"C11", "C12", "C44", "K", "G", "sound_speed_longitudinal_x"})
    EXPECT_NEAR(a.get_double(k), b.get_double(k), 1e-10 * std::abs(a.get_double(k))) << k;
  // Tolerance 2% of the T = 0 lattice sums: the body's constants are thermal averages of the bond
  // curvatures at T* = 0.01, measured 1.0-1.2% above them (C11 98.88 vs 97.72, C12 56.29 vs 55.63,
  // C44 56.21 vs 55.63, K 70.48 vs 69.66); a thermal shift twice that, a wrong volume per node or
  // a missing factor fails. (C12 and C44 obey the Cauchy relation of pair potentials: a swap of
  // the two cannot be seen here.)
  const double kThermal = 0.02;
  const auto ref = fcc_lj_lattice_sum(1.5496, 2.5);
  std::printf("fcc LJ T* = 0.01 body: C11 %.5g C12 %.5g C44 %.5g K %.5g; T = 0 lattice sums: %.5g %.5g %.5g %.5g\n",
              a.get_double("C11"), a.get_double("C12"), a.get_double("C44"), a.get_double("K"), ref.C11, ref.C12,
              ref.C44, ref.K);
  EXPECT_NEAR(a.get_double("C11"), ref.C11, kThermal * ref.C11);
  EXPECT_NEAR(a.get_double("C12"), ref.C12, kThermal * ref.C12);
  EXPECT_NEAR(a.get_double("C44"), ref.C44, kThermal * ref.C44);
  EXPECT_NEAR(a.get_double("K"), ref.K, kThermal * ref.K);

  d.write("pd.toml", "units = \"lj\"\n[body]\nsource = \"body_h5\"\nfile = \"" + p +
                         "rb.h5\"\n[model]\nname = \"linear_tensor\"\n[run]\n"
                         "dt = 0.005\nsteps = 100\nthermo_every = 50\ndump_every = 50\nensemble = \"langevin\"\n"
                         "temperature = 0.01\ntau = 0.5\nseed = 5\ncontact = false\n");
  must(bin("cg-pd") + " -q -c " + p + "pd.toml -o " + p + "pd.h5");
  cg::io::H5mdReader pd(d / "pd.h5");
  EXPECT_EQ(pd.meta().natoms(), 64u);  // one node per unit cell
  EXPECT_GE(pd.frames(), 2u);
}
