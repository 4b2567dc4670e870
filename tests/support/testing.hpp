#pragma once
// Helpers shared by the tests: temporary folders, running the built tools as subprocesses,
// and paths to the build's binaries and the source tree's data.
#include <filesystem>
#include <string>
#include <vector>

namespace cg::testing {

struct RunResult {
  int status = -1;  // exit status (or 128+signal)
  std::string out;  // stdout
  std::string err;  // stderr
};

// A fresh folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  void write(const std::string& name, const std::string& text) const;

 private:
  std::filesystem::path path_;
};

std::filesystem::path bin_dir();     // $CG_BIN_DIR, else the build's bin/
std::filesystem::path source_dir();  // $CG_SOURCE_DIR, else the source tree
std::filesystem::path tool(const std::string& name);
// Runs a shell command line (sh -c), capturing stdout and stderr, without the Open MPI variables
// an MPI_Init in the test process added to its environment (a child mpirun would fail on them).
RunResult run(const std::string& command_line);

// A program run directly (no shell) in `cwd`, with its time and peak memory: killed (SIGKILL,
// status 128 + 9, timed_out set) after `timeout_s` seconds.
struct MeasuredRun : RunResult {
  double seconds = 0;
  double max_rss_mb = 0;  // peak resident set of the process (wait4)
  bool timed_out = false;
};
MeasuredRun run_measured(const std::vector<std::string>& argv, const std::filesystem::path& cwd, double timeout_s);
std::string read_text(const std::filesystem::path& p);
// Number of lines (newlines) in a tool's output: error messages must be exactly one line.
int count_lines(const std::string& s);
// Files in `dir` (names only), to check that failed runs leave nothing behind.
std::vector<std::string> list_dir(const std::filesystem::path& dir);

}  // namespace cg::testing
