// Durability: every tool killed with SIGKILL (no handler runs, no destructor, no atexit) at
// random moments of its run leaves under each final output name either nothing or a complete
// file that reads back (HDF5 outputs through the toolchain's readers, every frame; text
// outputs byte-identical to an uninterrupted run's). Kill moments: seeded uniform over the
// measured duration of a full run, plus one a random delay after the output's temporary file
// appears (the writing phase). A cg-pd run killed at a random moment restarts from the last
// checkpoint it committed and ends bitwise where the uninterrupted run ends.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <thread>

#include "cg/body/body_io.hpp"
#include "cg/density/density_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"

namespace fs = std::filesystem;
namespace t = cg::testing;
using Clock = std::chrono::steady_clock;

namespace {

pid_t spawn(const std::vector<std::string>& argv, const fs::path& cwd) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(cwd.c_str()) != 0) ::_exit(127);
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

int wait_status(pid_t pid) {
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

// True once the process has ended (not reaped: its pid stays ours until wait_status).
bool ended(pid_t pid) {
  siginfo_t info{};
  return ::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid;
}

// Whether the output's temporary exists anywhere under dir (cg-export writes into a folder).
bool temp_of(const fs::path& dir, const std::string& output) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->path().filename().string().rfind("." + output + ".tmp-", 0) == 0) return true;
  return false;
}

// A text output without its comment lines ('#': provenance headers carry the time and command).
std::string bytes(const fs::path& p) {
  std::istringstream in(t::read_text(p));
  std::string out;
  for (std::string line; std::getline(in, line);)
    if (line.rfind('#', 0) != 0) out += line + "\n";
  return out;
}

// A tool run: its inputs (made in `dir` by `prepare`), its outputs and how a complete one reads.
struct Job {
  std::string name;
  std::function<void(const fs::path&)> prepare;
  std::vector<std::string> argv;  // argv[0]: tool name
  std::vector<std::string> outputs;
  // Throws (or fails an expectation) unless the output is complete; `full` is the folder of the
  // uninterrupted run.
  std::function<void(const fs::path& out, const fs::path& full)> check;
};

void read_h5md_fully(const fs::path& p, const fs::path& full) {
  cg::io::H5mdReader r(p), ref(full);
  ASSERT_EQ(r.frames(), ref.frames()) << p;
  cg::Frame f;
  for (std::size_t i = 0; i < r.frames(); ++i) r.frame_into(i, f);
  EXPECT_EQ(f.x, ref.frame(ref.frames() - 1).x) << p;
}

void check_output(const fs::path& out, const fs::path& full) {
  const std::string ext = out.extension().string();
  if (ext != ".h5") {
    EXPECT_EQ(bytes(out), bytes(full)) << out << " differs from the uninterrupted run's";
    return;
  }
  ASSERT_TRUE(cg::h5::is_hdf5(out)) << out;
  const auto f = cg::h5::File::open_read(out);
  if (f.root().exists("checkpoint")) {  // intermediate checkpoints carry no provenance
    const auto x = f.root().read<double>("checkpoint/x"), v = f.root().read<double>("checkpoint/v");
    EXPECT_EQ(x.size(), cg::h5::File::open_read(full).root().read<double>("checkpoint/x").size());
    EXPECT_EQ(v.size(), x.size());
    return;
  }
  ASSERT_TRUE(f.root().exists("provenance")) << out << ": no /provenance (written last)";
  if (f.root().exists("h5md")) return read_h5md_fully(out, full);
  if (f.root().has_attr("format") && f.root().attr_string("format") == "cg-body") {
    const auto b = cg::body::read_body(out), ref = cg::body::read_body(full);
    EXPECT_EQ(b.x, ref.x);
    EXPECT_EQ(b.C, ref.C);
    return;
  }
  if (f.root().exists("atoms")) {
    const auto d = cg::density::read_density_atoms(out), ref = cg::density::read_density_atoms(full);
    EXPECT_EQ(d.mean, ref.mean);
    EXPECT_EQ(f.root().read<double>("fields/mass_density"),
              cg::h5::File::open_read(full).root().read<double>("fields/mass_density"));
    return;
  }
  EXPECT_TRUE(f.root().exists("sources")) << out << ": unknown output";  // dispersion.h5
}

class Durability : public ::testing::Test {
 protected:
  static t::TempDir& shared() {
    static t::TempDir d;
    return d;
  }
  static void SetUpTestSuite() {
    const fs::path s = shared().path();
    write(s / "md.toml",
          "units = \"lj\"\nmasses = [1.0]\n[lattice]\nstyle = \"fcc\"\nconstant = 1.5496\nreplicate = [4, 4, 4]\n"
          "[potential]\nstyle = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0\n[run]\ntemperature = 0.01\nensemble = "
          "\"langevin\"\n"
          "production_steps = 4000\nsample_every = 100\nseed = 5\n");
    must({t::tool("cg-md").string(), "-q", "-c", "md.toml", "-o", "traj.h5"}, s);
    must({t::tool("cg-density").string(), "traj.h5", "-q", "--set", "kernel.radius=2.0", "-o", "density.h5"}, s);
    must({t::tool("cg-body").string(), "density.h5", "-q", "-o", "body.h5"}, s);
    must({t::tool("cg-homogenize").string(), "body.h5", "-q", "--set", "spacing=1.5496", "-o", "hom.h5"}, s);
    std::ofstream dump(s / "in.dump");
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0, 10);
    for (int f = 0; f < 100; ++f) {
      dump << "ITEM: TIMESTEP\n"
           << 10 * f
           << "\nITEM: NUMBER OF ATOMS\n500\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z vx "
              "vy vz\n";
      for (int i = 1; i <= 500; ++i) dump << i << " 1 " << u(rng) << ' ' << u(rng) << ' ' << u(rng) << " 0.1 0.2 0.3\n";
    }
  }
  static void write(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
  static void must(const std::vector<std::string>& argv, const fs::path& cwd) {
    const auto r = t::run_measured(argv, cwd, 300);
    ASSERT_EQ(r.status, 0) << argv[0] << ": " << r.err;
  }
  static std::function<void(const fs::path&)> copy(std::vector<std::string> files) {
    return [files](const fs::path& d) {
      for (const auto& f : files) fs::copy_file(shared() / f, d / f);
    };
  }

  // A full run (timed), then `kills` runs killed at seeded random moments and one killed a random
  // delay after its first output's temporary appears; checks every output name after each.
  void kill_at_random_moments(const Job& job, int kills, unsigned seed) {
    t::TempDir full;
    if (job.prepare) job.prepare(full.path());
    auto argv = job.argv;
    argv[0] = t::tool(argv[0]).string();
    const auto t0 = Clock::now();
    ASSERT_EQ(wait_status(spawn(argv, full.path())), 0) << job.name << ": the uninterrupted run failed";
    const double T = std::chrono::duration<double>(Clock::now() - t0).count();
    for (const auto& o : job.outputs) ASSERT_TRUE(fs::exists(full / o)) << o;
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.02, 0.98);
    int absent = 0, complete = 0;
    for (int k = 0; k <= kills; ++k) {
      t::TempDir d;
      if (job.prepare) job.prepare(d.path());
      const pid_t pid = spawn(argv, d.path());
      const auto start = Clock::now();
      if (k < kills) {
        std::this_thread::sleep_for(std::chrono::duration<double>(u(rng) * T));
      } else {  // in the writing phase: after the first output's temporary appears
        // (the temporary, or the final name itself if a writer were not atomic)
        while (!temp_of(d.path(), fs::path(job.outputs[0]).filename().string()) && !fs::exists(d / job.outputs[0]) &&
               !ended(pid) && std::chrono::duration<double>(Clock::now() - start).count() < 2 * T + 5)
          std::this_thread::sleep_for(std::chrono::microseconds(200));
        const double left = std::max(0.0, T - std::chrono::duration<double>(Clock::now() - start).count());
        std::this_thread::sleep_for(std::chrono::duration<double>(u(rng) * left));
      }
      ::kill(pid, SIGKILL);
      wait_status(pid);
      for (const auto& o : job.outputs) {
        SCOPED_TRACE(job.name + ": kill " + std::to_string(k) + ", output " + o);
        if (!fs::exists(d / o)) {
          ++absent;
          continue;
        }
        ++complete;
        check_output(d / o, full / o);
      }
    }
    RecordProperty(job.name, "full run " + std::to_string(T) + " s; after the kills " + std::to_string(absent) +
                                 " outputs absent, " + std::to_string(complete) + " complete");
  }
};

}  // namespace

TEST_F(Durability, CgMd) {
  kill_at_random_moments(
      {"cg-md", copy({"md.toml"}), {"cg-md", "-q", "-c", "md.toml", "-o", "traj.h5"}, {"traj.h5"}, nullptr}, 3, 11);
}

TEST_F(Durability, CgMdImport) {
  kill_at_random_moments({"cg-md import",
                          copy({"in.dump"}),
                          {"cg-md", "import", "in.dump", "--mass", "1=1.0", "-o", "traj.h5"},
                          {"traj.h5"},
                          nullptr},
                         3, 12);
}

TEST_F(Durability, CgDensity) {
  kill_at_random_moments({"cg-density",
                          copy({"traj.h5"}),
                          {"cg-density", "traj.h5", "-q", "--set", "kernel.radius=2.0", "--set",
                           "fields.per_frame=true", "-o", "density.h5"},
                          {"density.h5"},
                          nullptr},
                         3, 13);
}

TEST_F(Durability, CgBodyHomogenizeRescale) {
  kill_at_random_moments(
      {"cg-body", copy({"density.h5"}), {"cg-body", "density.h5", "-q", "-o", "body.h5"}, {"body.h5"}, nullptr}, 3, 14);
  kill_at_random_moments({"cg-homogenize",
                          copy({"body.h5"}),
                          {"cg-homogenize", "body.h5", "-q", "--set", "spacing=1.5496", "-o", "hom.h5"},
                          {"hom.h5"},
                          nullptr},
                         3, 15);
  kill_at_random_moments({"cg-rescale",
                          copy({"hom.h5"}),
                          {"cg-rescale", "hom.h5", "-q", "--set", "horizon=3.0", "-o", "res.h5"},
                          {"res.h5"},
                          nullptr},
                         3, 16);
}

TEST_F(Durability, CgDispersion) {
  auto prep = [](const fs::path& d) {
    fs::copy_file(shared() / "body.h5", d / "body.h5");
    std::ofstream(d / "disp.toml") << "[path]\nlattice = \"fcc\"\na = 1.5496\npoints = 400\n[source.body]\nkind = "
                                      "\"body\"\nfile = \"body.h5\"\nclass_tolerance = 0.05\n";
  };
  kill_at_random_moments({"cg-dispersion",
                          prep,
                          {"cg-dispersion", "-c", "disp.toml", "-o", "d.csv", "--no-figure"},
                          {"d.csv", "d.h5", "d.body.band.yaml"},
                          nullptr},
                         3, 17);
}

TEST_F(Durability, CgExport) {
  kill_at_random_moments({"cg-export micromodulus",
                          copy({"body.h5"}),
                          {"cg-export", "micromodulus", "body.h5", "-q", "-o", "exp"},
                          {"exp/micromodulus.csv"},
                          nullptr},
                         3, 20);
  kill_at_random_moments(
      {"cg-export pair",
       copy({"body.h5"}),
       {"cg-export", "pair", "body.h5", "-q", "--set", "pair.covariance=isotropic_mean", "-o", "exp"},
       {"exp/pair.table", "exp/pair.in"},
       nullptr},
      3, 21);
  kill_at_random_moments({"cg-export peri",
                          copy({"hom.h5"}),
                          {"cg-export", "peri", "hom.h5", "-q", "--set", "peri.model=pmb", "-o", "exp"},
                          {"exp/body.data", "exp/in.pd"},
                          nullptr},
                         3, 22);
}

namespace {
const char* kPdRun =
    "units = \"lj\"\n[body]\nsource = \"lattice\"\nspacing = 1.0\nregion = \"block\"\nlo = [0, 0, 0]\nhi = [8, 8, "
    "8]\nperiodic = \"xyz\"\n"
    "density = 1.0\n[model]\nname = \"pmb\"\nc = 1.0\nhorizon = 1.5\n[run]\ndt = 0.02\nensemble = "
    "\"langevin\"\ntemperature = 0.01\n"
    "tau = 1.0\nseed = 9\nthermo_every = 50\ndump_every = 200\ncheckpoint_every = 100\n";
}

TEST_F(Durability, CgPd) {
  auto prep = [](const fs::path& d) {
    std::ofstream(d / "run.toml") << kPdRun
                                  << "steps = 2000\n[output]\nthermo = \"thermo.csv\"\ncheckpoint = \"ck.h5\"\n";
  };
  kill_at_random_moments(
      {"cg-pd", prep, {"cg-pd", "-q", "-c", "run.toml", "-o", "pd.h5"}, {"pd.h5", "thermo.csv", "ck.h5"}, nullptr}, 3,
      18);
}

// Killed at a random moment after its first checkpoint, a run restarted from the checkpoint it
// left continues bitwise: the final frame equals the uninterrupted run's.
TEST_F(Durability, CgPdRestartAfterKillContinuesBitwise) {
  const int steps = 2000;
  t::TempDir full;
  std::ofstream(full / "run.toml") << kPdRun << "steps = " << steps << "\n";
  const auto t0 = Clock::now();
  ASSERT_EQ(wait_status(spawn({t::tool("cg-pd").string(), "-q", "-c", "run.toml", "-o", "pd.h5"}, full.path())), 0);
  const double T = std::chrono::duration<double>(Clock::now() - t0).count();
  cg::io::H5mdReader ref(full / "pd.h5");
  const cg::Frame want = ref.frame(ref.frames() - 1);
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> u(0.3, 0.95);
  int restarted = 0;
  for (int k = 0; k < 3; ++k) {
    SCOPED_TRACE("kill " + std::to_string(k));
    t::TempDir d;
    std::ofstream(d / "run.toml") << kPdRun << "steps = " << steps << "\n[output]\ncheckpoint = \"ck.h5\"\n";
    const pid_t pid = spawn({t::tool("cg-pd").string(), "-q", "-c", "run.toml", "-o", "pd.h5"}, d.path());
    std::this_thread::sleep_for(std::chrono::duration<double>(u(rng) * T));
    ::kill(pid, SIGKILL);
    wait_status(pid);
    if (!fs::exists(d / "ck.h5")) continue;  // killed before the first checkpoint
    const auto done = cg::h5::File::open_read(d / "ck.h5").root().open("checkpoint").attr_int("step");
    ASSERT_GT(done, 0);
    ASSERT_LE(done, steps);
    std::ofstream(d / "restart.toml") << kPdRun << "steps = " << steps - done << "\nrestart = \"ck.h5\"\n";
    ASSERT_EQ(wait_status(spawn({t::tool("cg-pd").string(), "-q", "-c", "restart.toml", "-o", "rest.h5"}, d.path())),
              0);
    cg::io::H5mdReader r(d / "rest.h5");
    const cg::Frame got = r.frame(r.frames() - 1);
    EXPECT_EQ(got.step, steps);
    EXPECT_EQ(got.x, want.x) << "restarted at step " << done;
    EXPECT_EQ(got.v, want.v);
    ++restarted;
  }
  EXPECT_GE(restarted, 1) << "no kill came after a checkpoint";
}
