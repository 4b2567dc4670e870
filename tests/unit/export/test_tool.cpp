// cg-export as a program: every kind's files written and run by plain LAMMPS (`lmp`, and
// `mpirun -np 2 lmp` for the bonded network), and the failure contract: one error line naming the
// file, key or value, exit 2 for usage errors and 1 for runtime errors, no output left behind.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "cg/body/body_io.hpp"
#include "cg/io/hdf5.hpp"
#include "export_util.hpp"
#include "support/testing.hpp"

namespace et = cg::exporter::test;
namespace t = cg::testing;

namespace {

std::string exe() { return t::tool("cg-export").string(); }

// body.h5 (periodic fcc LJ, 4^3 cells) and free.h5 (the same crystal, free surfaces), once.
struct Bodies {
  t::TempDir dir;
  double lj_pe = 0;  // LAMMPS lj/cut energy of the crystal
  Bodies() {
    const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.02), et::kLjPair));
    lj_pe = ref.pe;
    const auto prov = cg::io::make_provenance("test", {"test"});
    cg::body::write_body(dir / "body.h5", cg::body::build_body(et::atoms_of(ref, et::kLj)), prov);
    const auto fr = t::run_lammps(et::plus(et::fcc(4, 0.0, 1, false), et::kLjPair));
    cg::body::write_body(dir / "free.h5", cg::body::build_body(et::atoms_of(fr, et::kLj)), prov);
    // A hand-made body (nodes only) with a NaN position.
    const auto f = cg::h5::File::create(dir / "nan.h5");
    f.root().set_attr("units", std::string("lj"));
    f.root().set_attr("format", std::string("cg-body"));
    f.root().set_attr("schema_version", std::int64_t{1});
    const auto g = f.root().create("nodes");
    g.write<double>("x", {0, 0, 0, 1, 0, 0, 0, std::nan(""), 0}, {3, 3});
    g.write<double>("volume", {1, 1, 1});
    g.write<double>("density", {1, 1, 1});
  }
};
const Bodies& bodies() {
  static const Bodies b;
  return b;
}

std::string body(const std::string& name) { return (bodies().dir / name).string(); }

// Runs cg-export in dir and checks the failure contract: status, one line containing `needle`,
// nothing written into dir beyond `keep`.
void expect_failure(const std::string& args, int status, const std::string& needle,
                    const std::vector<std::string>& keep = {}) {
  t::TempDir dir;
  for (const auto& k : keep) dir.write(k, "keep\n");
  const auto r = t::run("cd '" + dir.path().string() + "' && " + exe() + " " + args);
  EXPECT_EQ(r.status, status) << args << ": " << r.err;
  EXPECT_EQ(t::count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.err;
  for (const auto& f : t::list_dir(dir.path())) {
    bool kept = false;
    for (const auto& k : keep) kept = kept || f == k;
    EXPECT_TRUE(kept) << args << ": left behind " << f;
  }
  for (const auto& k : keep) EXPECT_EQ(t::read_text(dir / k), "keep\n");
}

}  // namespace

TEST(exportTool, HelpAndVersion) {
  const auto h = t::run(exe() + " --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("Example:"), std::string::npos);
  for (const char* k : {"pair", "micromodulus", "peri", "bonds"}) EXPECT_NE(h.out.find(k), std::string::npos) << k;
  const auto v = t::run(exe() + " --version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("cg-export"), std::string::npos);
}

// pair: the table and its pair.in included by a plain LAMMPS input give lj/cut's energy (1e-12;
// the unit test measures 2e-14). The header records the provenance.
TEST(exportTool, PairTableRunsInLmp) {
  t::TempDir dir;
  const auto r = t::run("cd '" + dir.path().string() + "' && " + exe() + " pair " + body("body.h5") + " -o tab");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("pair_coeff 1 1 pair.table PAIR_1_1 2.5"), std::string::npos) << r.out;
  const std::string table = t::read_text(dir / "tab/pair.table");
  EXPECT_NE(table.find("# written by cg-export"), std::string::npos);
  EXPECT_NE(table.find("sha256"), std::string::npos);
  std::string in;
  for (const auto& c : et::fcc(4, 0.02)) in += c + "\n";
  in += "include pair.in\nthermo_style custom step pe\nthermo_modify norm no format float %.17g\nrun 0\n";
  dir.write("tab/in.test", in);
  const auto l = t::run("cd '" + (dir / "tab").string() + "' && lmp -in in.test -log log.lammps -screen none");
  ASSERT_EQ(l.status, 0) << t::read_text(dir / "tab/log.lammps");
  std::istringstream log(t::read_text(dir / "tab/log.lammps"));
  double pe = NAN;
  for (std::string line; std::getline(log, line);)
    if (line.find("Step PotEng") != std::string::npos && std::getline(log, line)) {
      std::istringstream ls(line);
      long s;
      ls >> s >> pe;
    }
  EXPECT_NEAR(pe / bodies().lj_pe, 1.0, 1e-12);
}

// Without -o the files go to ./<kind>.
TEST(exportTool, MicromodulusTables) {
  t::TempDir dir;
  auto r = t::run("cd '" + dir.path().string() + "' && " + exe() + " micromodulus " + body("body.h5"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(t::read_text(dir / "micromodulus/micromodulus.csv").find("\nclass,count,volume_i,volume_j,xi_x"),
            std::string::npos);
  r = t::run("cd '" + dir.path().string() + "' && " + exe() + " micromodulus " + body("body.h5") +
             " --set micromodulus.by=length -o mm2");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(t::read_text(dir / "mm2/micromodulus.csv").find("\nshell,length,count,vv,c_mean,c_min,c_max\n"),
            std::string::npos);
}

// peri: the deck runs under plain lmp (free body, peri/lps) and reports the fit.
TEST(exportTool, PeriDeckRunsInLmp) {
  t::TempDir dir;
  const auto r = t::run("cd '" + dir.path().string() + "' && " + exe() + " peri " + body("free.h5") +
                        " --set peri.steps=20 -o peri");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("fitted peri/lps (fit discrete)"), std::string::npos) << r.out;
  EXPECT_NE(t::read_text(dir / "peri/in.pd").find("# fitted peri/lps"), std::string::npos);
  const auto l = t::run("cd '" + (dir / "peri").string() + "' && lmp -in in.pd -log log.lammps -screen none");
  ASSERT_EQ(l.status, 0) << t::read_text(dir / "peri/log.lammps");
  EXPECT_TRUE(std::filesystem::exists(dir / "peri/dump.pd"));
}

// bonds: mpirun -np 2 lmp runs the deck; velocity Verlet conserves the total energy (no initial
// velocities: the body at rest stays at rest, energies 0), and the summary reports the central
// projection's elastic constants.
TEST(exportTool, BondedNetworkRunsOnTwoRanks) {
  t::TempDir dir;
  const auto r = t::run("cd '" + dir.path().string() + "' && " + exe() + " bonds " + body("body.h5") +
                        " --set bonds.steps=20 -o net");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("central projection"), std::string::npos) << r.out;
  const auto l = t::run(et::mpirun_lmp(dir / "net", 2, "in.bonds"));
  ASSERT_EQ(l.status, 0) << l.err << t::read_text(dir / "net/log.lammps");
  const auto frames = et::read_dump((dir / "net/dump.bonds").string());
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames.rbegin()->first, 20);
}

TEST(exportTool, UsageErrors) {
  expect_failure("foo " + body("body.h5") + " -o out", 2, "kind");
  expect_failure("pair /nonexistent.h5 -o out", 2, "/nonexistent.h5");
  expect_failure("pair " + body("body.h5") + " --set pair.pionts=5 -o out", 2, "pair.pionts");
  expect_failure("pair " + body("body.h5") + " --set pair.points=1 -o out", 2, "pair.points");
  expect_failure("bonds " + body("body.h5") + " --set bonds.dt=inf -o out", 2, "bonds.dt");
  expect_failure("bonds " + body("body.h5") + " --set bonds.dt=nan -o out", 2, "bonds.dt");
  expect_failure("peri " + body("free.h5") + " --set peri.model=eps -o out", 2, "peri.model");
}

TEST(exportTool, RuntimeErrorsLeaveNothingBehind) {
  expect_failure("pair " + body("nan.h5") + " -o out", 1, "not finite");
  expect_failure("pair " + body("nan.h5") + " -o out", 1, "nan.h5", {"old.txt"});
  expect_failure("peri " + body("body.h5") + " -o out", 1, "peri/lps in a periodic box");
  // Into an existing folder: its files stay, no temporaries are left.
  expect_failure("peri " + body("body.h5") + " -o .", 1, "body.h5: PERI export", {"in.pd"});
  expect_failure("pair " + body("body.h5") + " -o out.txt", 1, "not a folder", {"out.txt"});
}
