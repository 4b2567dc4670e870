#include "support/testing.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace cg::testing {

namespace {
// Open MPI refuses to run as root (CI and these machines are root) without these.
const bool g_env = [] {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 0);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 0);
  ::setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 0);
  return true;
}();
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

void TempDir::write(const std::string& name, const std::string& text) const {
  std::ofstream(path_ / name) << text;
}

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
  const std::string cmd = "(" + command_line + ") >'" + out.string() + "' 2>'" + err.string() + "' </dev/null";
  const int rc = std::system(cmd.c_str());
  RunResult r;
  if (WIFEXITED(rc)) r.status = WEXITSTATUS(rc);
  else if (WIFSIGNALED(rc)) r.status = 128 + WTERMSIG(rc);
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
