#include "cg/core/progress.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdio>

namespace cg {
namespace {
std::atomic<bool> g_quiet{false};
}

void set_quiet(bool q) { g_quiet = q; }
bool quiet() { return g_quiet; }
void info(const std::string& msg) {
  if (!g_quiet) std::fprintf(stderr, "%s\n", msg.c_str());
}
void warn(const std::string& msg) { std::fprintf(stderr, "warning: %s\n", msg.c_str()); }

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)),
      total_(total),
      enabled_(!g_quiet && ::isatty(2) && total > 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

Progress::~Progress() { done(); }

void Progress::tick(std::size_t n) {
  count_ += n;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ > std::chrono::milliseconds(200) || count_ >= total_) {
    last_ = now;
    draw(false);
  }
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void Progress::draw(bool final) {
  const double frac = total_ ? static_cast<double>(count_) / static_cast<double>(total_) : 1.0;
  const int width = 30, filled = static_cast<int>(frac * width + 0.5);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r%s [%s] %3.0f%% %zu/%zu %.1fs%s", label_.c_str(), bar.c_str(), 100 * frac, count_, total_,
               secs, final ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace cg
