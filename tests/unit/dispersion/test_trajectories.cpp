// Phonons from finite-temperature trajectories (cg::dispersion): real cg-md (LAMMPS) and cg-pd
// runs, analysed by the fluctuation method and the spectral energy density, against lattice
// dynamics at the same commensurate wave vectors. Seeded runs, jackknife error bars.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/config.hpp"
#include "cg/core/error.hpp"
#include "cg/dispersion/lattice_dynamics.hpp"
#include "cg/dispersion/pd_analytic.hpp"
#include "cg/dispersion/trajectory_modes.hpp"
#include "cg/io/h5md.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::dispersion;
using cg::testing::TempDir;

namespace {

// Largest |omega - omega_ref| / omega_ref over the curve's points and bands (ascending).
struct Deviation {
  double max_rel = 0, max_sigma_rel = 0, max_z = 0;
};
Deviation deviation(const Curve& c, const ForceConstants& ref) {
  const Curve r = solve_bands(ref, c.points, false);
  Deviation d;
  for (std::size_t p = 0; p < c.points.size(); ++p) {
    std::vector<double> wr(r.omega.begin() + static_cast<std::ptrdiff_t>(p * r.nbranch),
                           r.omega.begin() + static_cast<std::ptrdiff_t>((p + 1) * r.nbranch));
    std::sort(wr.begin(), wr.end());
    for (std::size_t b = 0; b < c.nbranch; ++b) {
      const double e = std::abs(c.w(p, b) - wr[b]) / wr[b];
      d.max_rel = std::max(d.max_rel, e);
      if (!c.omega_error.empty()) {
        const double s = c.omega_error[p * c.nbranch + b];
        d.max_sigma_rel = std::max(d.max_sigma_rel, s / wr[b]);
        d.max_z = std::max(d.max_z, std::abs(c.w(p, b) - wr[b]) / s);
      }
    }
  }
  return d;
}

BrillouinPath path(const std::string& lattice, double a) {
  PathSpec ps;
  ps.lattice = lattice;
  ps.a = a;
  return BrillouinPath(ps);
}

std::string run_tool(const std::string& tool, const TempDir& d, const std::string& cfg, const std::string& out) {
  const auto r =
      cg::testing::run(cg::testing::tool(tool).string() + " -q -c " + (d / cfg).string() + " -o " + (d / out).string());
  EXPECT_EQ(r.status, 0) << r.err;
  return (d / out).string();
}
}  // namespace

// fcc Lennard-Jones (4x4x4 cells, 256 atoms, rho* = 1.09: no neighbour shell near the cutoff,
// where the truncation step would act at T > 0), T* = 0.005 under a weak Langevin bath
// (damping 10: lines ~0.1 wide), 40000 steps, a frame every 10 (T = 200). At the 25
// commensurate points of the fcc path (q = 0 excluded) every band of the modal fluctuation
// estimator and of the SED (8 Hann segments, Lorentzian fits) is within 2% of the analytic
// lattice dynamics of the same crystal (measured: ~0.3% and ~0.8%: anharmonic shifts at T > 0
// and, for the SED, the 0.13 frequency resolution), with jackknife error bars below 1%.
TEST(dispersion_Md, FluctuationAndSedMatchLatticeDynamicsAtLowTemperature) {
  TempDir d;
  const std::string spec = R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
density = 1.09
replicate = [4, 4, 4]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
temperature = 0.005
ensemble = "langevin"
damping = 10.0
timestep = 0.005
equilibration_steps = 1000
production_steps = 40000
sample_every = 10
seed = 4242
)";
  d.write("md.toml", spec);
  const std::string traj = run_tool("cg-md", d, "md.toml", "traj.h5");
  const md::MdSpec s = spec_from_trajectory(traj);
  const ForceConstants ld = analytic_force_constants(s);
  TrajectoryOptions to;
  to.blocks = 8;
  const TrajectoryModes m = trajectory_modes(traj, path("fcc", s.a), to, true);
  EXPECT_EQ(m.map.crystal.nbasis(), 1u);
  EXPECT_EQ(m.map.ncells(), 256u);
  ASSERT_EQ(m.points.size(), 25u);
  const Deviation fl = deviation(fluctuation_curve(m, "modal"), ld);
  SedOptions so;
  so.segments = 8;
  const Curve sed = sed_curve(m, so);
  const Deviation sd = deviation(sed, ld);
  std::printf("modal: max rel %.4f (max sigma %.4f)   SED: max rel %.4f (max sigma %.4f)\n", fl.max_rel,
              fl.max_sigma_rel, sd.max_rel, sd.max_sigma_rel);
  EXPECT_LT(fl.max_rel, 0.02);
  EXPECT_LT(sd.max_rel, 0.02);
  EXPECT_LT(fl.max_sigma_rel, 0.01);
  EXPECT_LT(sd.max_sigma_rel, 0.01);
  for (double g : sed.linewidth) EXPECT_TRUE(g > 0 && g < 1.0) << g;  // resolution-limited lines
}

// LAMMPS fix phonon's estimator Phi(q) = k_B T G^-1(q) needs ergodic sampling of every mode's
// amplitude: a harmonic chain (16 atoms, LAMMPS bond_style harmonic, mu = M = h = 1) under a
// Langevin bath near critical damping (damping 2), 200000 steps (T = 10000). Each of the 8
// commensurate frequencies agrees with 2 sin(kappa/2) within 4 jackknife standard errors (20
// blocks), and those errors are below 1.5% (measured 0.4-1.2%, ~1/(2 sqrt(n_eff)); the largest
// at the zone boundary, where w(q) is real: half the samples). The modal estimator on the same
// frames: within 2% and 4 sigma (measured 1.6%, 2.4 sigma).
TEST(dispersion_Md, FixPhononEstimatorOnHarmonicChain) {
  TempDir d;
  d.write("chain.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [16]
[potential]
style = "harmonic"
spring = 1.0
[run]
temperature = 0.01
ensemble = "langevin"
timestep = 0.05
damping = 2.0
equilibration_steps = 2000
production_steps = 200000
sample_every = 5
seed = 777
)");
  const std::string traj = run_tool("cg-md", d, "chain.toml", "chain.h5");
  const ForceConstants ld = analytic_force_constants(spec_from_trajectory(traj));
  TrajectoryOptions to;
  to.blocks = 20;
  const TrajectoryModes m = trajectory_modes(traj, path("chain", 1.0), to, false);
  ASSERT_EQ(m.points.size(), 8u);
  EXPECT_NEAR(m.kT, 0.01, 0.001);  // kinetic temperature of the frames (statistical, ~2%)
  const Deviation fp = deviation(fluctuation_curve(m, "fix_phonon"), ld);
  const Deviation mo = deviation(fluctuation_curve(m, "modal"), ld);
  std::printf("fix_phonon: max rel %.4f, max z %.2f, max sigma %.4f;  modal: max rel %.4f, max z %.2f\n", fp.max_rel,
              fp.max_z, fp.max_sigma_rel, mo.max_rel, mo.max_z);
  EXPECT_LT(fp.max_z, 4.0);
  EXPECT_LT(fp.max_sigma_rel, 0.015);
  EXPECT_LT(mo.max_rel, 0.02);
  EXPECT_LT(mo.max_z, 4.0);
}

// A PD run (cg-pd, linear bond model on a periodic simple cubic lattice: 6^3 nodes, spacing 1,
// horizon 2.5 with LAMMPS' partial volumes, rho = c = 1; Langevin tau = 50, 30000 steps, a
// frame every 10): the SED and the modal estimator at the 21 commensurate points of the sc path
// match the analytic lattice sum of the same PD lattice within 2% (measured ~0.4%).
TEST(dispersion_Pd, PdRunSpectrumMatchesItsAnalyticCurve) {
  TempDir d;
  d.write("pd.toml", R"(units = "lj"
[body]
source = "lattice"
spacing = 1.0
region = "block"
lo = [0.0, 0.0, 0.0]
hi = [6.0, 6.0, 6.0]
periodic = "xyz"
density = 1.0
[model]
name = "linear"
c = 1.0
horizon = 2.5
[run]
dt = 0.02
steps = 30000
dump_every = 10
thermo_every = 30000
ensemble = "langevin"
temperature = 1e-6
tau = 50.0
seed = 99
contact = false
)");
  const std::string traj = run_tool("cg-pd", d, "pd.toml", "pd.h5");
  PdLattice pl;
  pl.c = 1;
  pl.horizon = 2.5;
  pl.spacing = 1;
  pl.density = 1;
  const ForceConstants ref = pd_lattice_force_constants(pl);
  TrajectoryOptions to;
  const TrajectoryModes m = trajectory_modes(traj, path("sc", 1.0), to, true);
  ASSERT_EQ(m.points.size(), 21u);
  SedOptions so;
  so.segments = 8;
  const Deviation sd = deviation(sed_curve(m, so), ref), fl = deviation(fluctuation_curve(m, "modal"), ref);
  std::printf("PD run: SED max rel %.4f, modal max rel %.4f\n", sd.max_rel, fl.max_rel);
  EXPECT_LT(sd.max_rel, 0.02);
  EXPECT_LT(fl.max_rel, 0.02);
}

// Bad trajectories: a file that is not H5MD, an NPT run's changing box (phonons need a fixed
// box), a selection beyond the frames; and the range reader against the frame reader.
TEST(dispersion_Md, BadTrajectoriesAreRefused) {
  TempDir d;
  d.write("not.h5", "plain text");
  TrajectoryOptions to;
  EXPECT_THROW(trajectory_modes((d / "not.h5").string(), path("fcc", 1.6), to, false), Error);
  d.write("npt.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
density = 1.0
replicate = [3, 3, 3]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
temperature = 0.1
ensemble = "npt"
damping = 0.5
timestep = 0.005
production_steps = 200
sample_every = 50
seed = 3
)");
  const std::string traj = run_tool("cg-md", d, "npt.toml", "npt.h5");
  try {
    trajectory_modes(traj, path("fcc", 1.5874), to, false);
    ADD_FAILURE() << "a changing box was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("fixed box"), std::string::npos) << e.what();
  }
  to.first = 100;
  EXPECT_THROW(trajectory_modes(traj, path("fcc", 1.5874), to, false), UsageError);
  // io::H5mdReader::frames_into (the range reader the analysis streams with) returns exactly the
  // frames frame_into does: positions, images, velocities, the changing NPT box, step and time.
  io::H5mdReader rd(traj);
  std::vector<Frame> block;
  rd.frames_into(1, 3, block);
  ASSERT_EQ(block.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const Frame one = rd.frame(1 + k);
    EXPECT_EQ(block[k].x, one.x);
    EXPECT_EQ(block[k].v, one.v);
    EXPECT_EQ(block[k].image, one.image);
    EXPECT_EQ(block[k].step, one.step);
    EXPECT_EQ(block[k].time, one.time);
    EXPECT_EQ(block[k].box.h(), one.box.h());
    EXPECT_EQ(block[k].box.lo, one.box.lo);
  }
  EXPECT_THROW(rd.frames_into(3, 5, block), Error);  // beyond the last frame
}

// A body the pipeline builds, run by cg-pd with its own linearized bonds (linear_tensor: the
// full micromodulus tensor): fcc LJ at T = 0 (a = 1.5496, lj/cut 2.5, 4 x 4 x 4 cells), the
// atomistic body written by cg-body's library, Langevin tau = 50 at T = 1e-4 for 20000 steps of
// dt = 0.005 (a frame every 10). The SED and the modal estimator of the run at the commensurate
// fcc path points match the Bloch analysis of the same body.h5 within 2%.
TEST(dispersion_Pd, BodyRunWithItsOwnBondsMatchesItsBlochCurve) {
  TempDir d;
  const double a = 1.5496;
  char lat[64];
  std::snprintf(lat, sizeof lat, "lattice fcc %.17g", 4.0 / (a * a * a));
  const auto ref = cg::testing::run_lammps({"units lj", "atom_style atomic", "boundary p p p", lat,
                                            "region box block 0 4 0 4 0 4", "create_box 1 box", "create_atoms 1 box",
                                            "mass 1 1.0", "pair_style lj/cut 2.5", "pair_coeff * * 1.0 1.0"});
  body::AtomSet atoms;
  atoms.units = "lj";
  atoms.box = ref.box;
  atoms.mean = ref.x;
  atoms.covariance.assign(9 * ref.natoms(), 0.0);
  atoms.mass.assign(ref.natoms(), 1.0);
  atoms.species = ref.type;
  atoms.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  const body::Body b = body::build_body(atoms);
  body::write_body(d / "body.h5", b, io::make_provenance("test", {"test"}));
  d.write("pd.toml", "units = \"lj\"\n[body]\nsource = \"body_h5\"\nfile = \"" + (d / "body.h5").string() + R"("
[model]
name = "linear_tensor"
[run]
dt = 0.005
steps = 20000
dump_every = 10
thermo_every = 20000
ensemble = "langevin"
temperature = 1e-4
tau = 50.0
seed = 7
contact = false
)");
  const std::string traj = run_tool("cg-pd", d, "pd.toml", "pd.h5");
  const ForceConstants fc = body_force_constants(b, BodyLatticeOptions{});
  TrajectoryOptions to;
  const TrajectoryModes m = trajectory_modes(traj, path("fcc", a), to, true);
  ASSERT_GE(m.points.size(), 5u);
  SedOptions so;
  so.segments = 8;
  const Deviation sd = deviation(sed_curve(m, so), fc), fl = deviation(fluctuation_curve(m, "modal"), fc);
  std::printf("linear_tensor body run: %zu points, SED max rel %.4f, modal max rel %.4f\n", m.points.size(), sd.max_rel,
              fl.max_rel);
  EXPECT_LT(sd.max_rel, 0.02);
  EXPECT_LT(fl.max_rel, 0.02);
}
