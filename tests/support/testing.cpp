#include "support/testing.hpp"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <thread>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace cg::testing {

namespace {

// Open MPI refuses to run as root (CI and these machines are root) without these.
const bool g_env = [] {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  ::setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 0);
  return true;
}();

// The names of the environment's Open MPI / PMIx variables.
std::set<std::string> mpi_env_names() {
  std::set<std::string> names;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv(*e);
    if (kv.rfind("OMPI_", 0) == 0 || kv.rfind("PMIX_", 0) == 0) names.insert(kv.substr(0, kv.find('=')));
  }
  return names;
}
// Those the test process started with, g_env's included (set before main, so before any MPI_Init).
const std::set<std::string> g_initial_mpi_env = mpi_env_names();

// "unset NAME; ..." for the Open MPI / PMIx variables added since the start: Open MPI's singleton
// (MPI_Init in this process, e.g. for an embedded LAMMPS) sets its job's, and a child `mpirun`
// that inherits them takes itself for a process of that job and fails.
std::string unset_added_mpi_env() {
  std::string s;
  for (const auto& n : mpi_env_names())
    if (g_initial_mpi_env.count(n) == 0) s += "unset " + n + "; ";
  return s;
}
}  // namespace

TempDir::TempDir() {
  std::random_device rd;
  const char* base = std::getenv("TMPDIR");
  path_ = std::filesystem::path(base ? base : "/tmp") /
          ("cg-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!std::getenv("CG_KEEP_TEST_FILES")) std::filesystem::remove_all(path_, ec);
}

void TempDir::write(const std::string& name, const std::string& text) const { std::ofstream(path_ / name) << text; }

std::filesystem::path bin_dir() {
  const char* b = std::getenv("CG_BIN_DIR");
  return b ? b : CG_TEST_BIN_DIR;
}

std::filesystem::path source_dir() {
  const char* s = std::getenv("CG_SOURCE_DIR");
  return s ? s : CG_TEST_SOURCE_DIR;
}

std::filesystem::path tool(const std::string& name) { return bin_dir() / name; }

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

int count_lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

RunResult run(const std::string& command_line) {
  TempDir io;
  const auto out = io / "stdout", err = io / "stderr";
  const std::string cmd =
      "(" + unset_added_mpi_env() + command_line + ") >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int rc = std::system(cmd.c_str());
  RunResult r;
  if (WIFEXITED(rc))
    r.status = WEXITSTATUS(rc);
  else if (WIFSIGNALED(rc))
    r.status = 128 + WTERMSIG(rc);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

MeasuredRun run_measured(const std::vector<std::string>& argv, const std::filesystem::path& cwd, double timeout_s) {
  TempDir io;
  const auto out = io / "stdout", err = io / "stderr";
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644),
              e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int in = ::open("/dev/null", O_RDONLY);
    if (o < 0 || e < 0 || in < 0 || ::chdir(cwd.c_str()) != 0) ::_exit(127);
    ::dup2(o, 1);
    ::dup2(e, 2);
    ::dup2(in, 0);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  MeasuredRun r;
  int st = 0;
  struct rusage ru {};
  while (true) {
    const pid_t w = ::wait4(pid, &st, WNOHANG, &ru);
    if (w == pid) break;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (t > timeout_s && !r.timed_out) {
      ::kill(pid, SIGKILL);
      r.timed_out = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.max_rss_mb = static_cast<double>(ru.ru_maxrss) / 1024.0;
  if (WIFEXITED(st))
    r.status = WEXITSTATUS(st);
  else if (WIFSIGNALED(st))
    r.status = 128 + WTERMSIG(st);
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

std::vector<std::string> list_dir(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

}  // namespace cg::testing
