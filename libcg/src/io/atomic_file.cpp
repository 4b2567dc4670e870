#include "cg/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <random>

#include "cg/core/error.hpp"

namespace cg::io {
namespace {

constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
// Fixed storage so the signal handler only touches async-signal-safe state.
std::array<std::array<char, kPathMax>, kSlots> g_paths{};
std::array<volatile sig_atomic_t, kSlots> g_used{};
std::mutex g_mutex;
std::string g_note;
void (*g_hook)() = nullptr;
bool g_installed = false;

void remove_all() {
  for (int i = 0; i < kSlots; ++i)
    if (g_used[i]) {
      ::unlink(g_paths[i].data());
      g_used[i] = 0;
    }
}

void at_exit() {
  bool any = false;
  for (int i = 0; i < kSlots; ++i) any = any || g_used[i];
  if (any && g_hook) g_hook();
  if (any && !g_note.empty()) std::fprintf(stderr, "%s\n", g_note.c_str());
  remove_all();
}

void on_signal(int sig) {
  remove_all();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void install() {
  if (g_installed) return;
  g_installed = true;
  std::atexit(at_exit);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, on_signal);
}

void fsync_path(const std::filesystem::path& p, bool dir) {
  const int fd = ::open(p.c_str(), dir ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

AtomicOutput::AtomicOutput(std::filesystem::path final_path) : final_(std::move(final_path)) {
  if (final_.empty()) throw UsageError("output path is empty");
  const auto dir = final_.has_parent_path() ? final_.parent_path() : std::filesystem::path(".");
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw Error(final_.string() + ": output folder '" + dir.string() + "' does not exist");
  if (std::filesystem::is_directory(final_, ec)) throw Error(final_.string() + ": is a folder");
  std::random_device rd;
  temp_ = dir / ("." + final_.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                 std::to_string(rd() % 1000000));
  if (temp_.string().size() >= kPathMax) throw Error(final_.string() + ": path too long");
  std::lock_guard lock(g_mutex);
  install();
  for (int i = 0; i < kSlots; ++i)
    if (!g_used[i]) {
      std::strncpy(g_paths[i].data(), temp_.c_str(), kPathMax - 1);
      g_used[i] = 1;
      slot_ = i;
      break;
    }
  if (slot_ < 0) throw Error("too many outputs open at once");
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
  std::lock_guard lock(g_mutex);
  if (slot_ >= 0) g_used[slot_] = 0;
}

void AtomicOutput::commit() {
  std::error_code ec;
  if (!std::filesystem::exists(temp_, ec)) throw Error(final_.string() + ": nothing was written");
  fsync_path(temp_, false);
  std::filesystem::rename(temp_, final_, ec);
  if (ec) throw Error(final_.string() + ": cannot rename the finished output into place: " + ec.message());
  fsync_path(final_.has_parent_path() ? final_.parent_path() : ".", true);
  committed_ = true;
  std::lock_guard lock(g_mutex);
  if (slot_ >= 0) g_used[slot_] = 0;
  slot_ = -1;
}

void set_abnormal_exit_note(const std::string& note) {
  std::lock_guard lock(g_mutex);
  g_note = note;
}

void set_abnormal_exit_hook(void (*hook)()) {
  std::lock_guard lock(g_mutex);
  g_hook = hook;
}

}  // namespace cg::io
