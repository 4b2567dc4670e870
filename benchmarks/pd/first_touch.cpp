// First-touch cost of anonymous memory on this machine: maps MB megabytes, touches one byte per
// 4 KiB page (the kernel's page fault and zeroing, and on a VM the host backing the page), then
// writes it all (memset: the memory's own speed), three times in one process (the later rounds
// get pages the process freed). THP = 1 advises transparent huge pages (as cg-pd's large arrays),
// 0 forbids them.
// Build and run: g++ -O2 benchmarks/pd/first_touch.cpp -o /tmp/first_touch && /tmp/first_touch 300 1
#include <sys/mman.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: first_touch MB THP(0|1)\n");
    return 2;
  }
  const std::size_t bytes = std::strtoull(argv[1], nullptr, 10) << 20;
  const bool thp = std::atoi(argv[2]) != 0;
  auto now = [] { return std::chrono::steady_clock::now(); };
  for (int round = 1; round <= 3; ++round) {
    void* m = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) {
      std::perror("mmap");
      return 1;
    }
    auto* p = static_cast<volatile char*>(m);
    madvise(m, bytes, thp ? MADV_HUGEPAGE : MADV_NOHUGEPAGE);
    const auto t0 = now();
    for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 1;
    const auto t1 = now();
    std::memset(m, 2, bytes);
    const auto t2 = now();
    const double touch = std::chrono::duration<double>(t1 - t0).count();
    const double fill = std::chrono::duration<double>(t2 - t1).count();
    std::printf("round %d, %zu MB, THP %d: first touch %.3f s (%.2f GB/s), memset %.3f s (%.1f GB/s)\n", round,
                bytes >> 20, thp ? 1 : 0, touch, static_cast<double>(bytes) / touch / 1e9, fill,
                static_cast<double>(bytes) / fill / 1e9);
    munmap(m, bytes);
  }
  return 0;
}
