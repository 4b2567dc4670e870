// A user's own LAMMPS run through the toolchain: plain `lmp` (EAM copper at 300 K, dump custom)
// -> cg-md import with the run's pair commands -> cg-density's box-spanning cell kernel, whose
// Hardy stress per frame is LAMMPS' own pressure tensor; -> cg-body builds a body from it.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"

namespace t = cg::testing;

namespace {

std::string bin(const std::string& tool) { return t::tool(tool).string(); }

// The system both plain LAMMPS runs start from: 108 Cu atoms (Cu_u3), Nose-Hoover at 300 K.
const std::string kCuSystem = R"(units metal
atom_style atomic
boundary p p p
lattice fcc 3.615
region box block 0 3 0 3 0 3
create_box 1 box
create_atoms 1 box
mass 1 63.55
pair_style eam
pair_coeff * * Cu_u3.eam
velocity all create 600 4928 mom yes rot yes dist gaussian
fix 1 all nvt temp 300 300 0.1
timestep 0.002
)";

// The plain LAMMPS run: 108 Cu atoms (Cu_u3, the file's mass), Nose-Hoover at 300 K with zero
// total momentum, a frame and a thermo row every 25 steps, full precision.
void lammps_run(const t::TempDir& d) {
  d.write("in.cu", kCuSystem + R"(thermo_style custom step pxx pyy pzz pxy pxz pyz
thermo_modify format float %.17g
thermo 25
dump 1 all custom 25 dump.cu id type x y z vx vy vz ix iy iz
dump_modify 1 format float %.17g sort id
write_data system.data
run 100
)");
  const auto r = t::run("cd '" + d.path().string() + "' && lmp -in in.cu -log log.cu -screen none");
  ASSERT_EQ(r.status, 0) << r.err;
}

// step -> pxx pyy pzz pxy pxz pyz from LAMMPS' log (bar).
std::map<long, std::array<double, 6>> thermo_pressure(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::map<long, std::array<double, 6>> p;
  bool table = false;
  for (std::string line; std::getline(in, line);) {
    if (line.find("Step") != std::string::npos && line.find("Pxx") != std::string::npos) {
      table = true;
      continue;
    }
    if (line.rfind("Loop time", 0) == 0) table = false;
    if (!table) continue;
    std::istringstream s(line);
    long step;
    std::array<double, 6> v{};
    if (s >> step >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5]) p[step] = v;
  }
  return p;
}

}  // namespace

// Per frame, cg-density's cell-kernel stress (potential + kinetic about the box's mean velocity)
// equals minus LAMMPS' pressure tensor to 1e-9 of its magnitude (the dump and the log carry 17
// digits; the two sums differ in order only; total momentum is zero, so the kinetic parts agree).
// The imported trajectory records the potential: cg-body makes a body of it.
TEST(Import, PlainLammpsEamRunGivesLammpsStressAndABody) {
  t::TempDir d;
  lammps_run(d);
  const std::string p = d.path().string() + "/";
  auto r =
      t::run(bin("cg-md") + " import " + p + "dump.cu --data " + p + "system.data --units metal --timestep 0.002 " +
             "--pair 'pair_style eam' --pair 'pair_coeff * * Cu_u3.eam' -q -o " + p + "traj.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  {
    cg::io::H5mdReader rd(d / "traj.h5");
    EXPECT_NE(rd.meta().potential.find("eam"), std::string::npos) << rd.meta().potential;
    EXPECT_EQ(rd.frames(), 5u);
  }
  r = t::run(bin("cg-density") + " " + p +
             "traj.h5 -q --set kernel.type=cell --set grid.points=[1.0,1.0,1.0] "
             "--set fields.per_frame=true -o " +
             p + "cell.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto P = thermo_pressure(d / "log.cu");
  ASSERT_EQ(P.size(), 5u);
  auto c = cg::h5::File::open_read(d / "cell.h5");
  const auto S = c.root().read<double>("frames/fields/stress");  // [F, 1, 6], bar
  ASSERT_EQ(S.size(), 6 * P.size());
  std::size_t f = 0;
  for (const auto& [step, v] : P) {
    const double scale = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]);
    for (std::size_t k = 0; k < 6; ++k)
      EXPECT_NEAR(S[6 * f + k], -v[k], 1e-9 * scale) << "step " << step << " component " << k;
    ++f;
  }
  r = t::run(bin("cg-body") + " " + p + "traj.h5 -q -o " + p + "body.h5");
  ASSERT_EQ(r.status, 0) << r.err;
}

// The potential given as a TOML table through -c, or as a LAMMPS input file; bad potentials
// and keys are one error line, exit status 2, and no output.
TEST(Import, PotentialFromConfigOrInputFileAndBadInput) {
  t::TempDir d;
  lammps_run(d);
  const std::string p = d.path().string() + "/";
  d.write("import.toml", "units = \"metal\"\ntimestep = 0.002\ndata = \"" + p +
                             "system.data\"\n[potential]\nstyle = \"eam\"\nfile = \"Cu_u3.eam\"\n");
  auto r = t::run(bin("cg-md") + " import " + p + "dump.cu -c " + p + "import.toml -q -o " + p + "a.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  r = t::run(bin("cg-md") + " import " + p + "dump.cu --data " + p + "system.data --units metal --potential " + p +
             "in.cu -q -o " + p + "b.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"a.h5", "b.h5"}) {
    cg::io::H5mdReader rd(d / f);
    EXPECT_NE(rd.meta().potential.find("Cu_u3.eam"), std::string::npos) << f;
    EXPECT_EQ(rd.meta().units, "metal") << f;
  }
  auto bad = [&](const std::string& args, const std::string& needle) {
    const auto out = d / "bad.h5";
    const auto res = t::run(bin("cg-md") + " import " + p + "dump.cu --data " + p + "system.data --units metal " +
                            args + " -o " + out.string());
    EXPECT_EQ(res.status, 2) << args << "\n" << res.err;
    EXPECT_EQ(t::count_lines(res.err), 1) << res.err;
    EXPECT_NE(res.err.find(needle), std::string::npos) << res.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  };
  bad("--pair 'pair_style tersoff' --pair 'pair_coeff * * SiC.tersoff Si C'", "non-central");
  bad("--pair 'pair_style eam' --pair 'pair_coeff 1 2 Cu_u3.eam'", "pair_coeff * *");
  bad("--pair 'pair_style eam' --pair 'pair_coeff * * NoSuch.eam'", "NoSuch.eam");
  bad("--set no_such_key=1", "no_such_key");
}

// Forces travel with the import: a plain LAMMPS run (EAM Cu, 108 atoms, Nose-Hoover at 300 K,
// which leaves the force array alone) dumping fx fy fz -> cg-md import stores them in
// /particles/all/force, equal to the dump's values (17 digits: 1e-12 relative), and cg-body's
// tdep model fits them ("trajectory" forces), reporting the run's temperature.
TEST(Import, DumpForcesAreStoredAndFitByTdep) {
  t::TempDir d;
  d.write("in.cu", kCuSystem + R"(thermo 10
run 500
dump 1 all custom 20 dump.cu id type x y z vx vy vz fx fy fz ix iy iz
dump_modify 1 format float %.17g sort id
write_data system.data
run 2000
)");
  auto r = t::run("cd '" + d.path().string() + "' && lmp -in in.cu -log log.cu -screen none");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string p = d.path().string() + "/";
  r = t::run(bin("cg-md") + " import " + p + "dump.cu --data " + p + "system.data --units metal --timestep 0.002 " +
             "--pair 'pair_style eam' --pair 'pair_coeff * * Cu_u3.eam' -q -o " + p + "traj.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  // First frame of the dump: forces of atoms 1..108 (columns 8-10).
  std::ifstream in(d / "dump.cu");
  std::vector<double> fd;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("ITEM: ATOMS", 0) == 0) {
      for (int k = 0; k < 108 && std::getline(in, line); ++k) {
        std::istringstream s(line);
        double v[13];
        for (double& x : v) s >> x;
        fd.insert(fd.end(), {v[8], v[9], v[10]});
      }
      break;
    }
  {
    cg::io::H5mdReader rd(d / "traj.h5");
    ASSERT_TRUE(rd.has_force());
    const cg::Frame f = rd.frame(0);
    ASSERT_EQ(f.f.size(), fd.size());
    for (std::size_t k = 0; k < fd.size(); ++k) EXPECT_NEAR(f.f[k], fd[k], 1e-12 * (1 + std::abs(fd[k])));
  }
  r = t::run(bin("cg-body") + " " + p + "traj.h5 -q --set model=tdep -o " + p + "body.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  auto b = cg::h5::File::open_read(d / "body.h5");
  EXPECT_EQ(b.root().attr_string("model", "force_constants"), "tdep");
  EXPECT_EQ(b.root().attr_string("forces", "force_constants"), "trajectory");
  // Mean temperature of 101 frames of 108 atoms (from the velocities: the import has no thermo).
  EXPECT_NEAR(b.root().attr_double("temperature"), 300, 30);
}
