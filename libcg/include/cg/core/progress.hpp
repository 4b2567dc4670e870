#pragma once
// A progress bar on stderr for long loops; silent when stderr is not a terminal or when the
// process is quiet (set_quiet). Thread-compatible: call tick() from one thread.
#include <chrono>
#include <cstddef>
#include <string>

namespace cg {

void set_quiet(bool quiet);
bool quiet();
// Informational message on stderr unless quiet.
void info(const std::string& msg);
// Warning on stderr (always shown).
void warn(const std::string& msg);

class Progress {
 public:
  Progress(std::string label, std::size_t total);
  ~Progress();
  void tick(std::size_t n = 1);
  void done();

 private:
  void draw(bool final);
  std::string label_;
  std::size_t total_, count_ = 0;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace cg
