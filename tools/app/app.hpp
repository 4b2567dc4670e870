#pragma once
// The shared command-line base of every cg-* tool: --help with an example, --version,
// -c/--config FILE, --set key=value (repeatable), -o/--output, --quiet; exit status 0 on
// success, 1 on a runtime error (cg::Error), 2 on a usage error (bad option, key or value).
// Errors print one line "tool: message" on stderr (rank 0 only under MPI).
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/core/config_keys.hpp"
#include "cg/io/provenance.hpp"

namespace cg::app {

// MPI start and end for App (defined in app_mpi.cpp, linked only by the tools that use it).
struct MpiHooks {
  void (*init)(int* argc, char*** argv, int* rank);
  int (*finish)(int code);  // worst exit code over the ranks; finalises MPI
};

class App {
 public:
  App(std::string name, std::string description, std::string example);

  CLI::App& cli() { return cli_; }
  const std::string& name() const { return name_; }
  // Adds -o/--output (required unless a default is given).
  void add_output(const std::string& default_path = "", const std::string& help = "output file");
  // Adds -c/--config and --set.
  void add_config(const std::string& help = "configuration file (TOML)");
  // The tool's key table (cg/core/config_keys.hpp): its keys in --help, --print-config (TOML of
  // the defaults) and --print-keys (Markdown table), and the checks load_config() makes.
  void add_keys(const KeyTable& keys);
  // --list-<what>: prints text() and exits 0 (e.g. --list-kernels).
  void add_list(const std::string& what, const std::string& help, std::function<std::string()> text);

  // Parses argv and calls body; maps exceptions to exit codes. MPI never starts here: --help,
  // --version and usage errors exit without it. With mpi (mpi_hooks() of app_mpi.hpp) the body
  // calls start_mpi() when it needs MPI; App::run then finalises it (the worst exit code over the
  // ranks). Only rank 0 prints (the launcher's rank before MPI starts). Tools without MPI do not
  // link it (one fewer set of libraries to load at start-up).
  int run(int argc, char** argv, const std::function<int()>& body, const MpiHooks* mpi = nullptr);
  // Starts MPI if this process was started by an MPI launcher (cg/core/launcher.hpp) and the
  // tool has MPI hooks; serial runs never start it. Sets rank. Returns whether MPI runs.
  bool start_mpi();

  // The configuration: the file given with -c (or `defaults` text when none), plus --set, bound
  // to the key table (checked before any work starts).
  // `keys` replaces the tool's table (a subcommand's own keys).
  Config load_config(const std::string& defaults = "", const KeyTable* keys = nullptr) const;
  io::Provenance provenance(const Config& cfg) const;

  std::string output;
  std::string config_path;
  std::vector<std::string> sets;
  bool quiet = false;
  int rank = 0;

 private:
  std::string name_;
  CLI::App cli_;
  const MpiHooks* mpi_ = nullptr;
  const KeyTable* keys_ = nullptr;
  // Flags that print a text and exit (--print-config, --print-keys, --list-*), in order.
  std::vector<std::pair<std::string, std::function<std::string()>>> early_;
  void add_early(const std::string& flag, const std::string& help, std::function<std::string()> text);
  bool mpi_started_ = false;
  int argc_ = 0;
  char** argv_raw_ = nullptr;
  std::vector<std::string> argv_;
};

}  // namespace cg::app
