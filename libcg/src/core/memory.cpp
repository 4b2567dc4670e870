#include "cg/core/memory.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include "cg/core/error.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

namespace cg {

void advise_huge_pages(void* p, std::size_t bytes) {
#ifdef MADV_HUGEPAGE
  if (p == nullptr || bytes == 0) return;
  constexpr std::uintptr_t huge = std::uintptr_t{2} << 20;
  const auto a = (reinterpret_cast<std::uintptr_t>(p) + huge - 1) & ~(huge - 1);
  const auto z = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(huge - 1);
  if (z > a) madvise(reinterpret_cast<void*>(a), z - a, MADV_HUGEPAGE);
#else
  (void)p, (void)bytes;
#endif
}

void populate(void* p, std::size_t bytes) {
  if (p == nullptr || bytes == 0) return;
  advise_huge_pages(p, bytes);
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto a = (reinterpret_cast<std::uintptr_t>(p) + page - 1) & ~(page - 1);
  const auto z = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(page - 1);
#ifdef MADV_POPULATE_WRITE
  if (z > a) madvise(reinterpret_cast<void*>(a), z - a, MADV_POPULATE_WRITE);
#endif
}

double physical_memory() {
  static const double bytes = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  return bytes;
}

void check_fits_in_memory(double bytes, const std::string& where, const std::string& what) {
  if (bytes <= physical_memory()) return;
  char b[96];
  std::snprintf(b, sizeof b, " needs %.3g GiB, more than this machine's memory (%.3g GiB)", bytes / 1073741824.0,
                physical_memory() / 1073741824.0);
  throw Error(where + ": " + what + b);
}

namespace {
bool g_heap_tuned = false;        // prefault_heap() has set the malloc thresholds
std::size_t g_heap_reserved = 0;  // heap bytes mapped by prefault_heap() and reserve_heap()
}  // namespace

void prefault_heap(std::size_t bytes) {
  constexpr std::size_t kReserve = std::size_t{30} << 20;  // below the mmap threshold: from the heap
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  g_heap_tuned = true;
  if (bytes == 0) return;
  const std::size_t reserve = std::max(bytes, kReserve);
  g_heap_reserved = bytes;  // populated: reserve_heap() maps the heap past this
  char* p = static_cast<char*>(std::malloc(reserve));
  if (p == nullptr) return;
  advise_huge_pages(p, reserve);  // the heap's next 30 MiB fault in 2 MiB pages
  populate(p, bytes);
  std::free(p);  // back to the heap's top, kept (trim threshold): later allocations reuse it
}

void reserve_heap(std::size_t bytes, void (*fill)(void*, std::size_t)) {
  constexpr std::size_t kChunk = std::size_t{16} << 20;  // below the mmap threshold: from the heap
  constexpr std::size_t kMax = std::size_t{1} << 30;     // the trim threshold is an int
  bytes = std::min(bytes, kMax);
  if (!g_heap_tuned || bytes <= g_heap_reserved) return;
  mallopt(M_TRIM_THRESHOLD, static_cast<int>(bytes + (std::size_t{64} << 20)));
  std::vector<std::pair<char*, std::size_t>> chunks;
  for (std::size_t got = g_heap_reserved; got < bytes; got += kChunk) {
    const std::size_t size = std::min(kChunk, bytes - got);
    char* p = static_cast<char*>(std::malloc(size));
    if (p == nullptr) break;
    chunks.emplace_back(p, size);
  }
  if (chunks.empty()) return;
  g_heap_reserved = bytes;
  // The chunks follow each other at the heap's top (one mapping): advised as one range, so no
  // 2 MiB page is lost at a chunk boundary.
  const auto [lo, hi] = std::minmax_element(chunks.begin(), chunks.end());
  advise_huge_pages(lo->first, static_cast<std::size_t>(hi->first - lo->first) + hi->second);
  for (const auto& [p, size] : chunks) fill(p, size);
  for (auto it = chunks.rbegin(); it != chunks.rend(); ++it) std::free(it->first);  // back to the top, kept
}

}  // namespace cg
