#include "app/app.hpp"

#include <cstdio>

#include "cg/core/error.hpp"
#include "cg/core/launcher.hpp"
#include "cg/core/memory.hpp"
#include "cg/core/progress.hpp"

namespace cg::app {

App::App(std::string name, std::string description, std::string example)
    : name_(std::move(name)), cli_(description, name_) {
  cli_.footer("Example:\n  " + example + "\n\nExit status: 0 success, 1 runtime error, 2 usage error.\n");
  cli_.set_version_flag("--version", name_ + " " + io::cg_version());
  cli_.add_flag("-q,--quiet", quiet, "no progress bars or informational messages");
}

void App::add_output(const std::string& default_path, const std::string& help) {
  auto* o = cli_.add_option("-o,--output", output, help);
  if (default_path.empty())
    o->required();
  else
    output = default_path;
}

void App::add_config(const std::string& help) {
  cli_.add_option("-c,--config", config_path, help)->check(CLI::ExistingFile);
  cli_.add_option("--set", sets, "override a configuration key: --set run.temperature=0.5 (repeatable)");
}

void App::add_keys(const KeyTable& keys) {
  keys_ = &keys;
  cli_.footer(keys.help() + "\n" + cli_.get_footer());
  add_early("--print-config", "print every configuration key with its default (TOML) and exit",
            [this] { return keys_->print_config(); });
  add_early("--print-keys", "print the configuration keys as a Markdown table and exit",
            [this] { return keys_->markdown(); });
}

void App::add_list(const std::string& what, const std::string& help, std::function<std::string()> text) {
  add_early("--list-" + what, help, std::move(text));
}

void App::add_early(const std::string& flag, const std::string& help, std::function<std::string()> text) {
  cli_.add_flag(flag, help);
  early_.emplace_back(flag, std::move(text));
}

Config App::load_config(const std::string& defaults, const KeyTable* keys) const {
  Config c = config_path.empty() ? (defaults.empty() ? Config() : Config::from_string(defaults, "<built-in defaults>"))
                                 : Config::from_file(config_path);
  for (const auto& s : sets) c.apply_override(s);
  if (keys == nullptr) keys = keys_;
  if (keys != nullptr) c.bind(*keys);
  return c;
}

io::Provenance App::provenance(const Config& cfg) const {
  io::Provenance p = io::make_provenance(name_, argv_);
  p.parameters = cfg.dump();
  if (!config_path.empty()) p.add_input(config_path);
  return p;
}

bool App::start_mpi() {
  if (mpi_started_) return true;
  if (mpi_ == nullptr || !launched_by_mpi()) return false;
  mpi_->init(&argc_, &argv_raw_, &rank);
  mpi_started_ = true;
  set_quiet(quiet || rank != 0);
  return true;
}

int App::run(int argc, char** argv, const std::function<int()>& body, const MpiHooks* mpi) {
  argv_.assign(argv, argv + argc);
  argc_ = argc;
  argv_raw_ = argv;
  mpi_ = mpi;
  const bool launched = mpi != nullptr && launched_by_mpi();
  rank = launched ? launcher_rank() : 0;
  auto finish = [&](int code) { return mpi_started_ ? mpi->finish(code) : code; };
  auto say = [&](const std::string& msg) {
    if (rank == 0) std::fprintf(stderr, "%s: %s\n", name_.c_str(), msg.c_str());
  };
  try {
    // --print-config, --print-keys, --list-*: print and exit before the other options are
    // checked (a tool's required input is not needed to list its keys).
    std::string early;
    for (int i = 1; i < argc; ++i)
      for (const auto& [flag, text] : early_)
        if (flag == argv[i]) early += text();
    if (!early.empty()) {
      if (rank == 0) std::printf("%s", early.c_str());
      return finish(0);
    }
    try {
      cli_.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
      if (rank == 0) std::printf("%s", cli_.help().c_str());
      return finish(0);
    } catch (const CLI::CallForAllHelp&) {
      if (rank == 0) std::printf("%s", cli_.help("", CLI::AppFormatMode::All).c_str());
      return finish(0);
    } catch (const CLI::CallForVersion&) {
      if (rank == 0) std::printf("%s\n", cli_.version().c_str());
      return finish(0);
    } catch (const CLI::ParseError& e) {
      say(std::string(e.what()) + " (see --help)");
      return finish(2);
    }
    set_quiet(quiet || rank != 0);
    // Runs that will not start MPI: pre-populate the heap (cg/core/memory.hpp; not for --help
    // and usage errors, ~5 ms); under a launcher malloc is left to the MPI library's memory hooks.
    if (!launched) prefault_heap(std::size_t{8} << 20);
    return finish(body());
  } catch (const UsageError& e) {
    say(e.what());
    return finish(2);
  } catch (const Error& e) {
    say(e.what());
    return finish(1);
  } catch (const std::exception& e) {
    say(std::string("internal error: ") + e.what());
    return finish(1);
  }
}

}  // namespace cg::app
