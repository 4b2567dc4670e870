#include "cg/core/memory.hpp"

#include <cstdint>
#include <cstdlib>

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

namespace cg {

void populate(void* p, std::size_t bytes) {
  if (p == nullptr || bytes == 0) return;
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto a = (reinterpret_cast<std::uintptr_t>(p) + page - 1) & ~(page - 1);
  const auto z = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(page - 1);
#ifdef MADV_POPULATE_WRITE
  if (z > a) madvise(reinterpret_cast<void*>(a), z - a, MADV_POPULATE_WRITE);
#endif
}

void prefault_heap(std::size_t bytes) {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  if (bytes == 0) return;
  char* p = static_cast<char*>(std::malloc(bytes));
  if (p == nullptr) return;
  populate(p, bytes);
  std::free(p);  // back to the heap's top, kept (trim threshold): later allocations reuse it
}

}  // namespace cg
