// Start-up of the tools that can run under MPI: serial runs (no MPI launcher in the environment)
// and --help, --version, --print-config and usage errors never start MPI, and --help does not
// load LAMMPS. An Open MPI told to use a point-to-point layer that does not exist
// (OMPI_MCA_pml=none_such) fails in MPI_Init, so a tool that starts MPI would fail here.
#include <gtest/gtest.h>

#include <string>

#include "support/testing.hpp"

namespace {

std::string bin(const std::string& t) { return cg::testing::tool(t).string(); }

// The command with an Open MPI that cannot start and without any launcher's variables.
std::string no_mpi(const std::string& cmd) {
  return "env -u OMPI_COMM_WORLD_SIZE -u OMPI_COMM_WORLD_RANK -u PMIX_RANK -u PMI_RANK -u PMI_SIZE "
         "OMPI_MCA_pml=none_such " +
         cmd;
}

}  // namespace

TEST(Startup, InformationalFlagsNeverStartMpi) {
  for (const std::string t : {"cg-md", "cg-density", "cg-dispersion"}) {
    for (const std::string flag : {"--help", "--version"}) {
      const auto r = cg::testing::run(no_mpi(bin(t) + " " + flag));
      EXPECT_EQ(r.status, 0) << t << " " << flag << ": " << r.err;
      EXPECT_FALSE(r.out.empty()) << t << " " << flag;
    }
  }
  const auto p = cg::testing::run(no_mpi(bin("cg-density") + " --print-config"));
  EXPECT_EQ(p.status, 0) << p.err;
  EXPECT_NE(p.out.find("[kernel]"), std::string::npos) << p.out;
}

TEST(Startup, UsageErrorsNeverStartMpi) {
  cg::testing::TempDir dir;
  // cg-md: a key that does not exist is refused before LAMMPS (and MPI) starts.
  const auto md = cg::testing::run(no_mpi(bin("cg-md") + " --set run.no_such_key=1 -o " + (dir / "t.h5").string()));
  EXPECT_EQ(md.status, 2) << md.err;
  EXPECT_EQ(cg::testing::count_lines(md.err), 1) << md.err;
  EXPECT_NE(md.err.find("no_such_key"), std::string::npos) << md.err;
  const auto d = cg::testing::run(no_mpi(bin("cg-density") + " --no-such-option"));
  EXPECT_EQ(d.status, 2) << d.err;
  EXPECT_EQ(cg::testing::count_lines(d.err), 1) << d.err;
  const auto m = cg::testing::run(no_mpi(bin("cg-density") + " -o " + (dir / "d.h5").string()));
  EXPECT_EQ(m.status, 2) << m.err;
  EXPECT_NE(m.err.find("missing the input trajectory"), std::string::npos) << m.err;
}

// A serial cg-density run on a trajectory (written by cg-md, which starts MPI for LAMMPS) with an
// Open MPI that cannot start.
TEST(Startup, SerialDensityRunNeverStartsMpi) {
  cg::testing::TempDir dir;
  const auto md = cg::testing::run(bin("cg-md") + " -q --set run.production_steps=20 --set run.sample_every=10 -o " +
                                   (dir / "traj.h5").string());
  ASSERT_EQ(md.status, 0) << md.err;
  const auto d = cg::testing::run(
      no_mpi(bin("cg-density") + " -q " + (dir / "traj.h5").string() + " -o " + (dir / "density.h5").string()));
  EXPECT_EQ(d.status, 0) << d.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "density.h5"));
}

// LAMMPS (liblammps and its ~40 libraries) is loaded only when a session starts: glibc's
// LD_DEBUG=files lists every library the process loads.
TEST(Startup, HelpDoesNotLoadLammps) {
  for (const std::string t : {"cg-md", "cg-dispersion"}) {
    const auto r =
        cg::testing::run("LD_DEBUG=files " + bin(t) + " --help 2>&1 >/dev/null | grep -c 'file=liblammps' || true");
    EXPECT_EQ(r.out, "0\n") << t << " loads liblammps at start-up";
  }
}
