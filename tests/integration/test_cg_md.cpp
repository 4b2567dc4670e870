// cg-md end to end: real LAMMPS runs checked against statistical mechanics, MPI against
// serial, dump import against the direct run, and every bad input against its error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>

#include "cg/io/h5md.hpp"
#include "support/testing.hpp"

using cg::testing::count_lines;
using cg::testing::run;
using cg::testing::TempDir;
using cg::testing::tool;

namespace {

std::string cg_md() { return tool("cg-md").string(); }

// Mean and standard error of a correlated series from `nblocks` block averages.
std::pair<double, double> block_mean(const std::vector<double>& x, int nblocks = 20) {
  const std::size_t b = x.size() / static_cast<std::size_t>(nblocks);
  std::vector<double> means;
  for (int k = 0; k < nblocks; ++k)
    means.push_back(std::accumulate(x.begin() + k * b, x.begin() + (k + 1) * b, 0.0) / static_cast<double>(b));
  const double m = std::accumulate(means.begin(), means.end(), 0.0) / nblocks;
  double v = 0;
  for (double y : means) v += (y - m) * (y - m);
  return {m, std::sqrt(v / (nblocks - 1) / nblocks)};
}

const std::string kFcc = R"(units = "lj"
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
ensemble = "nve"
temperature = 0.05
timestep = 0.005
production_steps = 200
sample_every = 50
seed = 87287
)";

}  // namespace

TEST(CgMd, DefaultRunNeedsNoSpecAndSaysWhereItWrote) {
  TempDir d;
  const auto r = run("cd " + d.path().string() + " && " + cg_md() + " --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find((d / "traj.h5").string()), std::string::npos) << r.out;
  cg::io::H5mdReader t(d / "traj.h5");
  EXPECT_EQ(t.meta().natoms(), 256u);
  EXPECT_EQ(t.frames(), 21u);
  EXPECT_TRUE(t.has_velocity());
  EXPECT_TRUE(t.has_thermo());
}

TEST(CgMd, HelpAndVersion) {
  auto h = run(cg_md() + " --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("Example:"), std::string::npos);
  auto v = run(cg_md() + " --version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("cg-md "), std::string::npos);
  auto bad = run(cg_md() + " --no-such-option");
  EXPECT_EQ(bad.status, 2);
}

// A periodic harmonic chain (spring mu, N atoms) in the canonical ensemble: each bond's
// extension u_{i+1}-u_i is Gaussian with variance (k_B T/mu)(1 - 1/N) (the N extensions sum
// to zero around the ring). Tolerance: 4 standard errors from 20 block averages.
TEST(CgMd, HarmonicChainBondVarianceIsKTOverMu) {
  TempDir d;
  const int N = 64;
  const double mu = 2.0, T = 0.02;
  d.write("chain.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [64]
[potential]
style = "harmonic"
spring = 2.0
[run]
ensemble = "langevin"
temperature = 0.02
damping = 1.0
timestep = 0.01
equilibration_steps = 2000
production_steps = 40000
sample_every = 20
seed = 2024
)");
  const auto r = run(cg_md() + " -q -c " + (d / "chain.toml").string() + " -o " + (d / "t.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader t(d / "t.h5");
  ASSERT_EQ(t.frames(), 2001u);
  EXPECT_EQ(t.meta().dimension, 1);
  std::vector<double> per_frame, temps;
  for (std::size_t k = 0; k < t.frames(); ++k) {
    const auto f = t.frame(k);
    double s = 0;
    for (int i = 0; i < N; ++i) {
      const int j = (i + 1) % N;
      double du = f.unwrapped(static_cast<std::size_t>(j))[0] - f.unwrapped(static_cast<std::size_t>(i))[0];
      if (j == 0) du += f.box.len[0];
      du -= 1.0;  // spacing
      s += du * du;
      EXPECT_EQ(f.x[3 * i + 1], 0.0);  // motion stays along x
    }
    per_frame.push_back(s / N);
    temps.push_back(f.thermo.temperature);
  }
  const auto [var, se] = block_mean(per_frame);
  const double expected = T / mu * (1.0 - 1.0 / N);
  EXPECT_NEAR(var, expected, 4 * se) << "variance " << var << " +- " << se << ", expected " << expected;
  EXPECT_LT(se / expected, 0.05);  // the check has teeth: 5% resolution or better
  const auto [tm, tse] = block_mean(temps);
  EXPECT_NEAR(tm, T, 4 * tse + 1e-3 * T);
}

// fcc LJ at low temperature: time-averaged positions (centre-of-mass drift removed) sit on the
// fcc lattice sites, and the mean temperature matches the Langevin target.
// Tolerances: sites to 0.01 a (thermal rms is ~0.005 a per frame, averaged over 200 frames);
// temperature to 4 standard errors of block averages.
TEST(CgMd, FccLjMeanPositionsOnLatticeSitesAndTargetTemperature) {
  TempDir d;
  d.write("fcc.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
density = 1.0
replicate = [4, 4, 4]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
ensemble = "langevin"
temperature = 0.01
damping = 0.5
timestep = 0.005
equilibration_steps = 1000
production_steps = 10000
sample_every = 50
seed = 5551
)");
  const auto r = run(cg_md() + " -q -c " + (d / "fcc.toml").string() + " -o " + (d / "t.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader t(d / "t.h5");
  const std::size_t n = t.meta().natoms(), nf = t.frames();
  const double a = std::cbrt(4.0);
  std::vector<Eigen::Vector3d> mean(n, Eigen::Vector3d::Zero());
  std::vector<double> temps;
  for (std::size_t k = 0; k < nf; ++k) {
    const auto f = t.frame(k);
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) com += f.unwrapped(i);
    com /= static_cast<double>(n);
    for (std::size_t i = 0; i < n; ++i) mean[i] += f.unwrapped(i) - com;
    temps.push_back(f.thermo.temperature);
  }
  // Reference: the centre of mass of a perfect lattice cell block is at the centre of the
  // atom sites, so compare with sites shifted by the lattice's own centre.
  const auto f0 = t.frame(0);
  Eigen::Vector3d site_com = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> sites;
  for (int ix = 0; ix < 4; ++ix)
    for (int iy = 0; iy < 4; ++iy)
      for (int iz = 0; iz < 4; ++iz)
        for (const auto& b : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.5, 0.5, 0), Eigen::Vector3d(0.5, 0, 0.5),
                              Eigen::Vector3d(0, 0.5, 0.5)}) {
          sites.push_back(a * (Eigen::Vector3d(ix, iy, iz) + b));
          site_com += sites.back();
        }
  site_com /= static_cast<double>(sites.size());
  ASSERT_EQ(sites.size(), n);
  double worst = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d m = mean[i] / static_cast<double>(nf);
    double best = 1e300;
    for (const auto& s : sites) best = std::min(best, f0.box.minimum_image(m - (s - site_com)).norm());
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.01 * a) << "largest distance of a mean position from its site";
  const auto [tm, tse] = block_mean(temps);
  EXPECT_NEAR(tm, 0.01, 4 * tse) << "mean T " << tm << " +- " << tse;
}

// Under mpirun -np 2, LAMMPS decomposes the domain; the initial frame is identical to the
// serial run (atoms come from one data file; velocity create loops over all atoms) and NVE thermo agrees to 1e-7
// relative over a short run (only the order of floating-point sums differs).
TEST(CgMd, MpiRunMatchesSerial) {
  TempDir d;
  d.write("s.toml", kFcc);
  const auto s = run(cg_md() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "serial.h5").string());
  ASSERT_EQ(s.status, 0) << s.err;
  const auto p = run("mpirun -np 2 --oversubscribe " + cg_md() + " -q -c " + (d / "s.toml").string() + " -o " +
                     (d / "mpi.h5").string());
  ASSERT_EQ(p.status, 0) << p.err;
  cg::io::H5mdReader a(d / "serial.h5"), b(d / "mpi.h5");
  ASSERT_EQ(a.frames(), b.frames());
  const auto fa = a.frame(0), fb = b.frame(0);
  EXPECT_EQ(fa.x, fb.x);
  // Velocities agree to round-off: the momentum removal sums over ranks in another order.
  for (std::size_t i = 0; i < fa.v.size(); ++i) EXPECT_NEAR(fa.v[i], fb.v[i], 1e-13) << i;
  for (std::size_t k = 0; k < a.frames(); ++k) {
    const auto ta = a.frame(k).thermo, tb = b.frame(k).thermo;
    EXPECT_NEAR(ta.potential_energy, tb.potential_energy, 1e-7 * std::abs(ta.potential_energy));
    EXPECT_NEAR(ta.temperature, tb.temperature, 1e-7 * ta.temperature);
  }
}

// A LAMMPS dump written during the run, in a scrambled column order, imports to the same
// frames bit for bit (positions, velocities, image flags, box).
TEST(CgMd, DumpImportEqualsTheDirectRun) {
  TempDir d;
  const auto dump = (d / "run.dump").string();
  d.write("s.toml", kFcc + "[lammps]\ncommands = [\"dump d all custom 50 " + dump +
                        " vx id x ix type y vy z iy vz iz\", \"dump_modify d sort id format float %.17g\"]\n");
  ASSERT_EQ(run(cg_md() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "direct.h5").string()).status, 0);
  const auto r = run(cg_md() + " import " + dump + " --mass 1=1.0 --timestep 0.005 -o " + (d / "imported.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader a(d / "direct.h5"), b(d / "imported.h5");
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_EQ(a.meta().id, b.meta().id);
  EXPECT_EQ(a.meta().species, b.meta().species);
  EXPECT_EQ(a.meta().mass, b.meta().mass);
  for (std::size_t k = 0; k < a.frames(); ++k) {
    const auto fa = a.frame(k), fb = b.frame(k);
    EXPECT_EQ(fa.step, fb.step);
    EXPECT_DOUBLE_EQ(fa.time, fb.time);
    EXPECT_EQ(fa.x, fb.x) << "frame " << k;
    EXPECT_EQ(fa.v, fb.v) << "frame " << k;
    EXPECT_EQ(fa.image, fb.image) << "frame " << k;
    EXPECT_EQ(fa.box.len, fb.box.len);
    EXPECT_EQ(fa.box.lo, fb.box.lo);
  }
}

// On 2 ranks each frame is gathered to rank 0 from the ranks' own atoms (MPI_Gatherv): every
// frame equals LAMMPS' own dump of the same run, sorted by id, bit for bit.
TEST(CgMd, TwoRankFramesEqualLammpsOwnDump) {
  TempDir d;
  const auto dump = (d / "run.dump").string();
  std::string spec = kFcc;  // hot enough that atoms cross the box faces within the run
  spec.replace(spec.find("temperature = 0.05"), 18, "temperature = 1.00");
  d.write("s.toml", spec + "[lammps]\ncommands = [\"dump d all custom 50 " + dump +
                        " id type x y z vx vy vz ix iy iz\", \"dump_modify d sort id format float %.17g\"]\n");
  const auto p = run("mpirun -np 2 --oversubscribe " + cg_md() + " -q -c " + (d / "s.toml").string() + " -o " +
                     (d / "mpi.h5").string());
  ASSERT_EQ(p.status, 0) << p.err;
  const auto r = run(cg_md() + " import " + dump + " --mass 1=1.0 --timestep 0.005 -o " + (d / "dump.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader a(d / "mpi.h5"), b(d / "dump.h5");
  ASSERT_EQ(a.frames(), b.frames());
  ASSERT_GT(a.frames(), 2u);
  std::size_t crossed = 0;  // atoms on the box faces cross them: image flags are exercised too
  for (std::size_t k = 0; k < a.frames(); ++k) {
    const auto fa = a.frame(k), fb = b.frame(k);
    EXPECT_EQ(fa.step, fb.step);
    EXPECT_EQ(fa.x, fb.x) << "frame " << k;
    EXPECT_EQ(fa.v, fb.v) << "frame " << k;
    EXPECT_EQ(fa.image, fb.image) << "frame " << k;
    for (const auto n : fa.image) crossed += n != 0 ? 1 : 0;
  }
  EXPECT_GT(crossed, 0u);
}

// Each bad input: exit status non-zero, exactly one error line naming the file and the
// problem, and no output (not even a temporary) left in the folder.
TEST(CgMd, BadInputsFailCleanly) {
  struct Case {
    std::string name, spec_extra, expect;
    int status;
  };
  const std::vector<Case> cases = {
      {"unknown key", "colour = \"red\"\n", "unknown key", 2},
      {"wrong type", "", "expected a number, got a string", 2},
      {"negative temperature", "", "must be >= 0", 2},
      {"zero atoms", "", "zero atoms", 2},
  };
  const std::vector<std::string> sets = {"", "--set run.temperature='\"hot\"'", "--set run.temperature=-3",
                                         "--set lattice.replicate=[0,1,1]"};
  for (std::size_t i = 0; i < cases.size(); ++i) {
    TempDir d;
    d.write("s.toml", kFcc + (cases[i].spec_extra.empty() ? "" : "[extra]\n" + cases[i].spec_extra));
    const auto r = run("cd " + d.path().string() + " && " + cg_md() + " -c s.toml " + sets[i] + " -o out.h5");
    EXPECT_EQ(r.status, cases[i].status) << cases[i].name << ": " << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << cases[i].name << ": " << r.err;
    EXPECT_NE(r.err.find(cases[i].expect), std::string::npos) << cases[i].name << ": " << r.err;
    // The message names where the bad value came from: the file, or the --set option.
    EXPECT_NE(r.err.find(i == 0 ? "s.toml:" : "--set "), std::string::npos) << cases[i].name << ": " << r.err;
    EXPECT_EQ(cg::testing::list_dir(d.path()), std::vector<std::string>{"s.toml"}) << cases[i].name;
  }
}

TEST(CgMd, MissingPotentialFileIsReportedByCgMd) {
  TempDir d;
  d.write("eam.toml", R"(units = "metal"
masses = [63.546]
[lattice]
style = "fcc"
constant = 3.615
replicate = [2, 2, 2]
[potential]
style = "eam"
file = "/nonexistent/Cu_u3.eam"
)");
  const auto r = run("cd " + d.path().string() + " && " + cg_md() + " -c eam.toml -o out.h5");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("eam.toml:9: key 'potential.file': no such potential file"), std::string::npos) << r.err;
  EXPECT_EQ(cg::testing::list_dir(d.path()).size(), 1u);
}

// What slips past validation reaches LAMMPS, which exits the process: its ERROR line stays
// visible, the log is named, and no output file exists under the final name.
TEST(CgMd, LammpsErrorsStayVisibleAndLeaveNoOutput) {
  TempDir d;
  d.write("s.toml", kFcc + "[lammps]\ncommands = [\"fix bad all no_such_fix_style\"]\n");
  const auto r = run("cd " + d.path().string() + " && " + cg_md() + " -c s.toml -o out.h5");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("ERROR"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_such_fix_style"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("out.lammps.log"), std::string::npos) << r.err;
  // the note names the running tool (the same hook serves every tool that embeds LAMMPS)
  EXPECT_NE(r.err.find("cg-md: LAMMPS stopped the run"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(d / "out.h5"));
  for (const auto& f : cg::testing::list_dir(d.path())) EXPECT_EQ(f.find(".tmp-"), std::string::npos) << f;
}

TEST(CgMd, ImportRejectsBadFiles) {
  TempDir d;
  d.write("junk.h5", "not a trajectory\n");
  auto r = run("cd " + d.path().string() + " && " + cg_md() + " import junk.h5 --mass 1=1 -o out.h5");
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("junk.h5"), std::string::npos) << r.err;
  // A truncated HDF5 trajectory.
  ASSERT_EQ(run("cd " + d.path().string() + " && " + cg_md() + " -q -o good.h5").status, 0);
  std::filesystem::copy_file(d / "good.h5", d / "cut.h5");
  std::filesystem::resize_file(d / "cut.h5", std::filesystem::file_size(d / "good.h5") / 3);
  r = run("cd " + d.path().string() + " && " + cg_md() + " import cut.h5 --mass 1=1 -o out2.h5");
  EXPECT_NE(r.status, 0);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("cut.h5"), std::string::npos) << r.err;
  // Missing masses for a type.
  d.write("a.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
          "ITEM: ATOMS id type x y z\n1 2 0.5 0.5 0.5\n");
  r = run("cd " + d.path().string() + " && " + cg_md() + " import a.dump --mass 1=1 -o out3.h5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no mass for atom type 2"), std::string::npos) << r.err;
  for (const auto& f : cg::testing::list_dir(d.path())) EXPECT_EQ(f.rfind("out", 0), std::string::npos) << f;
}

TEST(CgMd, ImportRefusesBrokenDumpsWithoutOutput) {
  TempDir d;
  d.write("nocol.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
          "ITEM: ATOMS id type x y\n1 1 0.5 0.5\n");
  d.write("grow.dump",
          "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
          "ITEM: ATOMS id type x y z\n1 1 0.5 0.5 0.5\n"
          "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n"
          "ITEM: ATOMS id type x y z\n1 1 0.5 0.5 0.5\n2 1 0.1 0.1 0.1\n");
  for (const auto& [file, expect] : std::vector<std::pair<std::string, std::string>>{
           {"nocol.dump", "nocol.dump:9: dump has no complete position columns"},
           {"grow.dump", "grow.dump:14: the atom count changes between frames"}}) {
    const auto r = run("cd " + d.path().string() + " && " + cg_md() + " import " + file + " --mass 1=1 -o out.h5");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(expect), std::string::npos) << r.err;
    for (const auto& f : cg::testing::list_dir(d.path())) EXPECT_EQ(f.find("out"), std::string::npos) << f;
  }
}

// The expert escape hatch: a whole LAMMPS input sets up the system; cg-md samples it.
TEST(CgMd, WholeLammpsInputFile) {
  TempDir d;
  d.write("in.lj",
          "units lj\natom_style atomic\nlattice fcc 0.8442\nregion b block 0 3 0 3 0 3\n"
          "create_box 1 b\ncreate_atoms 1 box\nmass 1 1.0\npair_style lj/cut 2.5\npair_coeff 1 1 1.0 1.0\n"
          "velocity all create 1.0 4711\nfix 1 all nve\n");
  d.write("s.toml", "[lammps]\ninput = \"" + (d / "in.lj").string() +
                        "\"\n[run]\ntimestep = 0.005\nproduction_steps = 100\nsample_every = 20\n");
  const auto r = run(cg_md() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "t.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader t(d / "t.h5");
  EXPECT_EQ(t.meta().natoms(), 108u);
  EXPECT_EQ(t.frames(), 6u);
  EXPECT_EQ(t.frame(5).step, 100);
  EXPECT_NEAR(t.frame(0).thermo.temperature, 1.0, 1e-12);
}

// NPT (Nose-Hoover barostat) holds the target pressure: block-averaged mean within 4 standard
// errors of P* = 0.5 after equilibration, the error itself below 1% of the target (measured
// 0.34%), so a barostat missing the target by 4% or more fails.
TEST(CgMd, NptHoldsTargetPressure) {
  TempDir d;
  d.write("s.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
density = 1.0
replicate = [4, 4, 4]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
[run]
ensemble = "npt"
temperature = 0.3
damping = 0.5
pressure = 0.5
pressure_damping = 2.0
timestep = 0.005
equilibration_steps = 5000
production_steps = 20000
sample_every = 20
seed = 99
)");
  const auto r = run(cg_md() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "t.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader t(d / "t.h5");
  std::vector<double> p;
  for (std::size_t k = 0; k < t.frames(); ++k) p.push_back(t.frame(k).thermo.pressure);
  const auto [m, se] = block_mean(p);
  EXPECT_NEAR(m, 0.5, 4 * se) << m << " +- " << se;
  std::printf("cg-md NPT: <P> = %.5f +- %.5f (target 0.5)\n", m, se);
  EXPECT_LT(se, 0.005);  // measured 0.0017: the window 4 se stays below 4% of the target
}

// A failure on rank 0 alone (its output folder is missing) ends every rank with the error
// instead of leaving the others waiting in LAMMPS (the `timeout` turns a hang into a failure).
TEST(CgMd, MpiFailureOnRankZeroEndsAllRanks) {
  TempDir d;
  d.write("s.toml", kFcc);
  const auto r = run("timeout 60 mpirun -np 2 --oversubscribe " + cg_md() + " -q -c " + (d / "s.toml").string() +
                     " -o " + (d / "missing/t.h5").string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.status, 124) << "timed out: a rank was left waiting";
  EXPECT_NE(r.err.find("output folder"), std::string::npos) << r.err;
}
