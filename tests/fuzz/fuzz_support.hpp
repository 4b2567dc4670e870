#pragma once
// Shared by the fuzz targets: the input as a file (a memfd, so no disk traffic), and the rule
// every target enforces: a reader either returns data that passes its invariants or throws
// cg::Error with a one-line message. Anything else (another exception, a multi-line message, a
// crash, a sanitizer report) is a finding: the target aborts.
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "cg/core/error.hpp"

namespace cg::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::abort();
}

// The bytes as a file readable by path (/proc/self/fd/N), closed on destruction.
class MemFile {
 public:
  MemFile(const std::uint8_t* data, std::size_t size) : fd_(::memfd_create("cg-fuzz", 0)) {
    if (fd_ < 0) finding("memfd_create failed");
    std::size_t done = 0;
    while (done < size) {
      const ssize_t w = ::write(fd_, data + done, size - done);
      if (w <= 0) finding("memfd write failed");
      done += static_cast<std::size_t>(w);
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  int fd_;
  std::string path_;
};

// Runs f; a cg::Error must be one line, any other exception is a finding.
template <class F>
void guarded(F&& f) {
  try {
    f();
  } catch (const cg::Error& e) {
    const std::string m = e.what();
    if (m.empty() || m.find('\n') != std::string::npos) finding("error message is not one line: '" + m + "'");
  } catch (const std::exception& e) {
    finding(std::string("unexpected exception: ") + e.what());
  } catch (...) {
    finding("unexpected non-std exception");
  }
}

}  // namespace cg::fuzz
