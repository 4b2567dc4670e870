// cg-pd as a program: model registry, error handling (one line, exit 1/2, no output left), and
// the projectile problem of LAMMPS examples/peri exported with --export-lammps and run by
// `mpirun -np 2 lmp`, compared with cg-pd's own run.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"

namespace t = cg::testing;

namespace {

std::string cgpd() { return t::tool("cg-pd").string(); }

const char* kData =
    "test\n\n4 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # peri\n\n"
    "1 1 1e-3 2 0.1 0.1 0.1\n2 1 1e-3 2 0.2 0.1 0.1\n3 1 1e-3 2 0.1 0.2 0.1\n4 1 1e-3 2 0.1 0.1 0.2\n";

std::string config(const std::string& data_file, double horizon, const std::string& extra = "") {
  std::ostringstream c;
  c << "units = \"si\"\n[body]\nsource = \"lammps_data\"\nfile = \"" << data_file << "\"\nlattice_spacing = 0.1\n"
    << "[model]\nname = \"pmb\"\nc = 1e10\nhorizon = " << horizon << "\n[run]\ndt = 1e-6\nsteps = 5\n"
    << extra;
  return c.str();
}

// Runs cg-pd in `dir` and checks the failure contract; returns stderr.
std::string expect_failure(const t::TempDir& dir, const std::string& needle) {
  const auto r = t::run("cd '" + dir.path().string() + "' && " + cgpd() + " -c run.toml -o pd.h5");
  EXPECT_TRUE(r.status == 1 || r.status == 2) << "status " << r.status << ": " << r.err;
  EXPECT_EQ(cg::testing::count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.err;
  for (const auto& f : t::list_dir(dir.path()))
    EXPECT_TRUE(f == "run.toml" || f == "body.data" || f == "body.h5") << "left behind: " << f;
  return r.err;
}

}  // namespace

TEST(pdTool, ListModels) {
  const auto r = t::run(cgpd() + " --list-models");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* m : {"pmb", "linear", "table", "pmb_bond", "lps"}) EXPECT_NE(r.out.find(m), std::string::npos) << m;
}

TEST(pdTool, RunsAndWritesH5md) {
  t::TempDir dir;
  dir.write("body.data", kData);
  // Node 2 (x0 = 0.2, 0.1, 0.1) is gripped and displaced by 1e-4 along x at t = 0.
  dir.write("run.toml", config("body.data", 0.15,
                               "[output]\nthermo = \"thermo.csv\"\ncheckpoint = \"ck.h5\"\n"
                               "[boundary.grip]\nkind = \"displacement\"\nvalue = [1e-4, 0, 0]\n"
                               "lo = [0.15, 0, 0]\nhi = [0.25, 0.15, 0.15]\n"));
  const auto r = t::run("cd '" + dir.path().string() + "' && " + cgpd() + " -q -c run.toml -o pd.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader h(dir / "pd.h5");
  EXPECT_EQ(h.meta().natoms(), 4u);
  EXPECT_EQ(h.frames(), 2u);
  const cg::Frame last = h.frame(1);
  for (std::size_t k = 0; k < 4; ++k) {
    if (h.meta().id[k] == 2) {
      EXPECT_DOUBLE_EQ(last.x[3 * k], 0.2 + 1e-4);
    }
  }
  std::ifstream csv(dir / "thermo.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find(",grip_fx,grip_fy,grip_fz"), std::string::npos) << header;
  EXPECT_TRUE(std::filesystem::exists(dir / "ck.h5"));
  EXPECT_TRUE(h.root().exists("particles/all/damage/value"));
}

// The trajectory lists the nodes by ascending id whatever the ids: consecutive (placed by id) or
// with gaps and out of order in the file (sorted), each with its own position.
TEST(pdTool, TrajectoryInIdOrder) {
  for (const bool gaps : {false, true}) {
    t::TempDir dir;
    std::string d = kData;
    if (gaps) {  // ids 40, 7, 300, 12 for the file's nodes 1-4
      d.replace(d.find("1 1 1e-3 2 0.1 0.1 0.1"), 1, "40");
      d.replace(d.find("2 1 1e-3 2 0.2"), 1, "7");
      d.replace(d.find("3 1 1e-3 2 0.1 0.2"), 1, "300");
      d.replace(d.find("4 1 1e-3 2 0.1 0.1 0.2"), 1, "12");
    }
    dir.write("body.data", d);
    dir.write("run.toml", config("body.data", 0.15));
    const auto r = t::run("cd '" + dir.path().string() + "' && " + cgpd() + " -q -c run.toml -o pd.h5");
    ASSERT_EQ(r.status, 0) << r.err;
    cg::io::H5mdReader h(dir / "pd.h5");
    const std::vector<std::int64_t> want =
        gaps ? std::vector<std::int64_t>{7, 12, 40, 300} : std::vector<std::int64_t>{1, 2, 3, 4};
    ASSERT_EQ(h.meta().id, want);
    // file nodes 2, 4, 1, 3 (gaps) or 1-4: their x0 at frame 0
    const std::vector<std::array<double, 3>> x0 = {{0.1, 0.1, 0.1}, {0.2, 0.1, 0.1}, {0.1, 0.2, 0.1}, {0.1, 0.1, 0.2}};
    const std::vector<std::size_t> file =
        gaps ? std::vector<std::size_t>{1, 3, 0, 2} : std::vector<std::size_t>{0, 1, 2, 3};
    const cg::Frame f0 = h.frame(0);
    for (std::size_t k = 0; k < 4; ++k)
      for (std::size_t c = 0; c < 3; ++c)
        EXPECT_EQ(f0.x[3 * k + c], x0[file[k]][c]) << "node " << k << " gaps " << gaps;
  }
}

TEST(pdTool, MissingVolumeColumn) {
  t::TempDir dir;
  std::string d = kData;
  d.replace(d.find("2 1 1e-3 2 0.2"), 14, "2 1 2 0.2");
  dir.write("body.data", d);
  dir.write("run.toml", config("body.data", 0.15));
  expect_failure(dir, "body.data:13:");
}

TEST(pdTool, ZeroDensity) {
  t::TempDir dir;
  std::string d = kData;
  d.replace(d.find("3 1 1e-3 2 "), 11, "3 1 1e-3 0 ");
  dir.write("body.data", d);
  dir.write("run.toml", config("body.data", 0.15));
  expect_failure(dir, "density must be positive");
}

TEST(pdTool, HorizonBelowSpacing) {
  t::TempDir dir;
  dir.write("body.data", kData);
  dir.write("run.toml", config("body.data", 0.05));
  const auto err = expect_failure(dir, "run.toml:");
  EXPECT_NE(err.find("horizon"), std::string::npos);
}

TEST(pdTool, UnknownKey) {
  t::TempDir dir;
  dir.write("body.data", kData);
  dir.write("run.toml", config("body.data", 0.15, "temprature = 3\n"));
  expect_failure(dir, "temprature");
}

TEST(pdTool, NanInBodyH5) {
  t::TempDir dir;
  {
    const auto f = cg::h5::File::create(dir / "body.h5");
    f.root().set_attr("units", std::string("si"));
    f.root().set_attr("format", std::string("cg-body"));
    f.root().set_attr("schema_version", std::int64_t{1});
    const auto g = f.root().create("nodes");
    g.write<double>("x", {0, 0, 0, 0.1, 0, 0, 0, std::nan(""), 0}, {3, 3});
    g.write<double>("volume", {1e-3, 1e-3, 1e-3});
    g.write<double>("density", {2, 2, 2});
  }
  dir.write("run.toml",
            "units = \"si\"\n[body]\nsource = \"body_h5\"\nfile = \"body.h5\"\nlattice_spacing = 0.1\n"
            "[model]\nname = \"pmb\"\nc = 1e10\nhorizon = 0.15\n[run]\ndt = 1e-6\nsteps = 5\n");
  expect_failure(dir, "not finite");
}

// The projectile problem (LAMMPS examples/peri/in.peri.pmb, 300 of its 1000 steps, before most
// of the fracture): cg-pd exports the deck, `mpirun -np 2 lmp` runs it, and cg-pd runs it too.
// Kinetic energy (sum 1/2 rho v^2, LAMMPS' convention) within 1% at every thermo step, summed
// damage within 2%: the physics is identical, but brittle fracture amplifies round-off (the
// summation orders differ), so the histories are not bitwise equal.
TEST(pdTool, ProjectileMatchesLammpsOnTwoRanks) {
  t::TempDir dir;
  const std::string d = dir.path().string();
  dir.write("in.mk",
            "units si\nboundary s s s\natom_style peri\natom_modify map array\nlattice sc 0.0005\n"
            "region target cylinder y 0.0 0.0 0.0050 -0.0050 0.0 units box\ncreate_box 1 target\n"
            "create_atoms 1 region target\nset group all density 2200\nset group all volume 1.25e-10\n"
            "write_data target.data\n");
  ASSERT_EQ(t::run("cd '" + d + "' && lmp -in in.mk -log none -screen none").status, 0);
  dir.write("run.toml",
            "units = \"si\"\n[body]\nsource = \"lammps_data\"\nfile = \"target.data\"\nlattice_spacing = 0.0005\n"
            "[model]\nname = \"pmb\"\nc = 1.6863e22\nhorizon = 0.0015001\ns00 = 0.0005\nalpha = 0.25\n"
            "[run]\ndt = 1.0e-7\nsteps = 300\nthermo_every = 50\n"
            "[indenter]\ncenter = [0.0, 0.00155, 0.0]\nvelocity = [0.0, -100.0, 0.0]\nradius = 0.0015\nk = 1e17\n"
            "[output]\nthermo = \"thermo.csv\"\n");
  auto r = t::run("cd '" + d + "' && " + cgpd() + " -q -c run.toml -o pd.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  r = t::run("cd '" + d + "' && " + cgpd() + " -q -c run.toml --export-lammps lmp");
  ASSERT_EQ(r.status, 0) << r.err;
  r = t::run("cd '" + d +
             "/lmp' && OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -np 2 --oversubscribe lmp -in "
             "in.pd -log log.lammps -screen none");
  ASSERT_EQ(r.status, 0) << r.err << t::read_text(dir / "lmp/log.lammps");
  // LAMMPS thermo: "Step c_ke PotEng TotEng"
  std::map<long, double> lke;
  {
    std::istringstream log(t::read_text(dir / "lmp/log.lammps"));
    std::string line;
    bool on = false;
    while (std::getline(log, line)) {
      if (line.rfind("Step c_ke", 0) == 0 || line.find("   Step ") != std::string::npos) {
        on = true;
        continue;
      }
      if (line.rfind("Loop time", 0) == 0) on = false;
      if (!on) continue;
      std::istringstream ls(line);
      long s;
      double ke;
      if (ls >> s >> ke) lke[s] = ke;
    }
  }
  ASSERT_EQ(lke.size(), 7u) << t::read_text(dir / "lmp/log.lammps");
  std::map<long, double> cke;
  {
    std::istringstream csv(t::read_text(dir / "thermo.csv"));
    std::string line;
    std::getline(csv, line);
    std::size_t col = 0;  // the lammps_ke column, found by name
    {
      std::stringstream hs(line);
      std::size_t k = 0;
      for (std::string c; std::getline(hs, c, ','); ++k)
        if (c == "lammps_ke") col = k;
    }
    ASSERT_GT(col, 0u) << line;
    while (std::getline(csv, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
      cke[std::stol(f[0])] = std::stod(f.at(col));
    }
  }
  for (const auto& [s, ke] : lke) {
    if (s == 0) continue;
    ASSERT_TRUE(cke.count(s)) << s;
    EXPECT_NEAR(cke[s] / ke, 1.0, 0.01) << "step " << s << ": cg-pd " << cke[s] << " LAMMPS " << ke;
  }
  // Summed damage at the last step.
  double ldmg = 0;
  {
    std::ifstream dump(dir / "lmp/dump.pd");
    std::string line;
    std::vector<std::string> block;
    while (std::getline(dump, line)) {
      if (line.rfind("ITEM: TIMESTEP", 0) == 0) block.clear();
      block.push_back(line);
    }
    bool atoms = false;
    for (const auto& l : block) {
      if (l.rfind("ITEM: ATOMS", 0) == 0) {
        atoms = true;
        continue;
      }
      if (!atoms) continue;
      std::istringstream ls(l);
      std::vector<double> v;
      for (double q; ls >> q;) v.push_back(q);
      ldmg += v.back();
    }
  }
  cg::io::H5mdReader h(dir / "pd.h5");
  std::vector<hsize_t> dims;
  const auto dmg = h.root().read<double>("particles/all/damage/value", &dims);
  double cdmg = 0;
  for (std::size_t k = (dims[0] - 1) * dims[1]; k < dims[0] * dims[1]; ++k) cdmg += dmg[k];
  EXPECT_GT(ldmg, 1.0);
  EXPECT_NEAR(cdmg / ldmg, 1.0, 0.02) << "cg-pd " << cdmg << " LAMMPS " << ldmg;
}

// Restart through the tool: 40 steps in one run equal 20 steps + checkpoint + 20 steps from
// run.restart, bitwise (positions and velocities of the final H5MD frame), with Langevin,
// contact and bond breaking active; the restarted file starts at step 20.
TEST(pdTool, RestartContinuesBitwise) {
  t::TempDir dir;
  const std::string base =
      "units = \"lj\"\n[body]\nsource = \"lattice\"\nspacing = 1.0\nregion = \"sphere\"\ncenter = [0,0,0]\nradius = "
      "4.0\n"
      "density = 1.0\nvelocity = [0.0, 0.0, -0.5]\n[model]\nname = \"pmb\"\nc = 1.0\nhorizon = 2.0001\ns00 = "
      "0.01\nalpha = 0.25\n"
      "[wall.floor]\naxis = \"z\"\nposition = -4.2\nside = \"above\"\nk = 100.0\n"
      "[run]\ndt = 0.02\nensemble = \"langevin\"\ntemperature = 0.01\ntau = 1.0\nseed = 3\n";
  dir.write("full.toml", base + "steps = 40\n");
  dir.write("first.toml", base + "steps = 20\n[output]\ncheckpoint = \"ck.h5\"\n");
  dir.write("second.toml", base + "steps = 20\nrestart = \"ck.h5\"\n");
  const std::string cd = "cd '" + dir.path().string() + "' && ";
  for (const auto& [cfg, out] :
       {std::pair{"full.toml", "full.h5"}, {"first.toml", "first.h5"}, {"second.toml", "second.h5"}}) {
    const auto r = t::run(cd + cgpd() + " -q -c " + cfg + " -o " + out);
    ASSERT_EQ(r.status, 0) << cfg << ": " << r.err;
  }
  cg::io::H5mdReader full(dir / "full.h5"), second(dir / "second.h5");
  const auto a = full.frame(full.frames() - 1), b = second.frame(second.frames() - 1);
  EXPECT_EQ(second.frame(0).step, 20);
  EXPECT_EQ(a.step, 40);
  EXPECT_EQ(b.step, 40);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.v, b.v);
  const auto broken = full.observable("broken_bonds");
  EXPECT_GT(broken.back(), 0.0);
}

namespace {

// A 12 x 5 x 5 PMB lattice bar, periodic in y and z, clamped at x = 0 and pulled at the far end.
std::string static_config(const std::string& extra) {
  return "units = \"lj\"\n[body]\nsource = \"lattice\"\nspacing = 1.0\nregion = \"block\"\nlo = [0, 0, 0]\nhi = [11, "
         "5, 5]\n"
         "periodic = \"yz\"\ndensity = 1.0\n[model]\nname = \"pmb\"\nc = 1.0\nhorizon = 2.01\n[run]\ncontact = false\n"
         "[boundary.clamp]\nkind = \"fixed\"\nlo = [-1, -1, -1]\nhi = [0.5, 9, 9]\n"
         "[boundary.pull]\nkind = \"displacement\"\nvalue = [0.01, 0, 0]\nlo = [10.5, -1, -1]\nhi = [12, 9, 9]\n" +
         extra;
}

}  // namespace

// [static] with output.stress and output.stress_field: the files carry the node stress per
// frame and the field on the grid (density.h5 layout). In equilibrium the clamp and the grip
// pull with opposite reactions (1e-7 of their size: the residual force summed over the ~250 free
// nodes is at most ~250 x 2e-11), and the stress field's xx component on the middle cross
// section (uniform strain there, 5.5 spacings from the ends, beyond the horizon 2) times the
// section area 25 is the force the bar transmits (1e-6).
TEST(pdTool, StaticSolveWritesStressAndField) {
  t::TempDir dir;
  dir.write(
      "run.toml",
      static_config("[static]\nrelative_tolerance = 1e-12\n[output]\nstress = true\nstress_field = \"stress.h5\"\n"
                    "thermo = \"thermo.csv\"\n[stress_field]\ngrid = [11, 5, 5]\nkernel.radius = 0.9\n"));
  const auto r = t::run("cd '" + dir.path().string() + "' && " + cgpd() + " -q -c run.toml -o pd.h5");
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader h(dir / "pd.h5");
  EXPECT_EQ(h.frames(), 2u);
  std::vector<hsize_t> dims;
  const auto s = h.root().read<double>("particles/all/stress/value", &dims);
  ASSERT_EQ(dims.size(), 3u);
  EXPECT_EQ(dims[0], 2u);
  EXPECT_EQ(dims[2], 9u);
  const auto f = cg::h5::File::open_read(dir / "stress.h5");
  f.root().read<double>("fields/stress", &dims);
  EXPECT_EQ(dims, (std::vector<hsize_t>{11, 5, 5, 6}));
  f.root().read<double>("frames/fields/stress_piola", &dims);
  EXPECT_EQ(dims, (std::vector<hsize_t>{2, 11, 5, 5, 9}));
  EXPECT_EQ(f.root().attr_string("creator"), "cg-pd");
  std::ifstream csv(dir / "thermo.csv");
  std::string line, last;
  while (std::getline(csv, line)) last = line;
  std::vector<double> v;
  std::stringstream ss(last);
  for (std::string c; std::getline(ss, c, ',');) v.push_back(std::stod(c));
  const double clamp = v[v.size() - 6], pull = v[v.size() - 3];
  EXPECT_GT(std::abs(pull), 0.0);
  EXPECT_NEAR(clamp, -pull, 1e-7 * std::abs(pull));
  const auto sig = f.root().read<double>("fields/stress");
  double mid = 0;
  for (std::size_t q = 0; q < 25; ++q) mid += sig[6 * (5 * 25 + q)] / 25;
  EXPECT_NEAR(mid * 25, -pull, 1e-6 * std::abs(pull));
}

TEST(pdTool, StaticRefusesLangevinAndBadTolerance) {
  t::TempDir dir;
  std::string c = static_config("[static]\n");
  c.replace(c.find("contact = false"), 15,
            "contact = false\nensemble = \"langevin\"\ntemperature = 0.0\ndt = 0.01\ntau = 1.0");
  dir.write("run.toml", c);
  expect_failure(dir, "nve");
  dir.write("run.toml", static_config("[static]\nrelative_tolerance = nan\n"));
  expect_failure(dir, "relative_tolerance");
}
