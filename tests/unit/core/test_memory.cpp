// cg/core/memory.hpp: populating pages is a pure performance measure. It must map the pages it
// is given (checked with mincore on fresh anonymous mappings, which start unmapped), only whole
// pages inside the range, never change what the memory holds; prefault_heap must leave
// populated memory in malloc's heap for the next allocations below the raised mmap threshold.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "cg/core/memory.hpp"

#if defined(__has_feature)
#define CG_CLANG_SANITIZER (__has_feature(address_sanitizer) || __has_feature(thread_sanitizer))
#else
#define CG_CLANG_SANITIZER 0
#endif

namespace {

const std::size_t kPage = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));

// Resident flags of the pages of [p, p + bytes) (p page-aligned).
std::vector<bool> resident(const void* p, std::size_t bytes) {
  std::vector<unsigned char> v((bytes + kPage - 1) / kPage);
  EXPECT_EQ(mincore(const_cast<void*>(p), bytes, v.data()), 0);
  std::vector<bool> r(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) r[i] = (v[i] & 1) != 0;
  return r;
}

// Whether this kernel has MADV_POPULATE_WRITE (Linux >= 5.14); populate() is a no-op without it.
bool kernel_populates() {
#ifdef MADV_POPULATE_WRITE
  void* p = mmap(nullptr, kPage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  const bool ok = madvise(p, kPage, MADV_POPULATE_WRITE) == 0;
  munmap(p, kPage);
  return ok;
#else
  return false;
#endif
}

// Why the heap tests cannot run here, or null: they need populate() to work and glibc's malloc
// (a sanitizer's allocator replaces it, and mallopt has no effect on that one).
const char* heap_untestable() {
  if (!kernel_populates()) return "kernel without MADV_POPULATE_WRITE";
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || CG_CLANG_SANITIZER
  return "a sanitizer's allocator replaces malloc (mallopt has no effect)";
#else
  return nullptr;
#endif
}

// Resident pages of the whole pages inside a malloc'ed block [p, p + bytes): (mapped, all).
std::pair<std::size_t, std::size_t> resident_inside(const char* p, std::size_t bytes) {
  const char* a = reinterpret_cast<const char*>((reinterpret_cast<std::uintptr_t>(p) + kPage - 1) & ~(kPage - 1));
  const auto r = resident(a, bytes - 2 * kPage);
  std::size_t mapped = 0;
  for (bool x : r) mapped += x ? 1 : 0;
  return {mapped, r.size()};
}

struct Mapping {
  std::size_t bytes;
  char* p;
  explicit Mapping(std::size_t pages)
      : bytes(pages * kPage),
        p(static_cast<char*>(mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0))) {}
  ~Mapping() { munmap(p, bytes); }
};

}  // namespace

TEST(coreMemory, PopulateMapsExactlyTheWholePagesOfItsRange) {
  if (!kernel_populates()) GTEST_SKIP() << "kernel without MADV_POPULATE_WRITE: populate() is documented as a no-op";
  Mapping m(64);
  for (bool r : resident(m.p, m.bytes)) ASSERT_FALSE(r) << "a fresh anonymous mapping starts unmapped";
  // From 100 bytes into page 3 to 200 bytes into page 40: whole pages 4..39 are populated, the
  // partial pages 3 and 40 and everything outside are not.
  cg::populate(m.p + 3 * kPage + 100, 37 * kPage + 100);
  const auto r = resident(m.p, m.bytes);
  for (std::size_t i = 0; i < r.size(); ++i) EXPECT_EQ(r[i], i >= 4 && i <= 39) << "page " << i;
}

TEST(coreMemory, PopulateKeepsContentsAndFreshPagesReadZero) {
  // Written data (a range not aligned to pages at either end) is unchanged.
  std::vector<std::uint32_t> v(1 << 20);
  std::iota(v.begin(), v.end(), 7u);
  cg::populate(reinterpret_cast<char*>(v.data()) + 123, v.size() * sizeof(std::uint32_t) - 500);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<std::uint32_t>(i + 7)) << i;
  // Populated fresh pages read zero.
  Mapping m(16);
  cg::populate(m.p, m.bytes);
  for (std::size_t i = 0; i < m.bytes; ++i) ASSERT_EQ(m.p[i], 0) << i;
  cg::populate(nullptr, 4096);  // no-op
  cg::populate(v.data(), 0);    // no-op
}

// After prefault_heap(8 MiB), a 4 MiB allocation comes from the main heap (below the raised
// mmap threshold of 32 MiB; malloc's default of 128 KiB would mmap it fresh, unmapped) and its
// pages are already mapped before anything writes them.
TEST(coreMemory, PrefaultHeapLeavesPopulatedMemoryForTheNextAllocations) {
  if (const char* why = heap_untestable()) GTEST_SKIP() << why;
  cg::prefault_heap(std::size_t{8} << 20);
  const std::size_t bytes = std::size_t{4} << 20;
  char* p = static_cast<char*>(std::malloc(bytes));
  ASSERT_NE(p, nullptr);
  const auto [mapped, pages] = resident_inside(p, bytes);
  EXPECT_EQ(mapped, pages) << mapped << " of " << pages << " pages mapped before the first write";
  std::free(p);
  // And the heap stays usable.
  std::vector<std::vector<double>> blocks;
  for (int k = 0; k < 64; ++k) blocks.emplace_back(std::size_t{1} << (10 + k % 12), static_cast<double>(k));
  for (int k = 0; k < 64; ++k)
    for (double x : blocks[static_cast<std::size_t>(k)]) ASSERT_EQ(x, static_cast<double>(k));
}

namespace {

// The VmFlags line of the /proc/self/smaps entry of the mapping that contains address a.
std::string vm_flags_at(const void* a) {
  std::FILE* f = std::fopen("/proc/self/smaps", "r");
  if (f == nullptr) return {};
  char line[512];
  bool inside = false;
  std::string flags;
  const auto x = reinterpret_cast<std::uintptr_t>(a);
  while (std::fgets(line, sizeof line, f)) {
    unsigned long lo = 0, hi = 0;
    if (std::sscanf(line, "%lx-%lx ", &lo, &hi) == 2 && std::strchr(line, '-') < std::strchr(line, ' ')) {
      inside = x >= lo && x < hi;
    } else if (inside && std::strncmp(line, "VmFlags:", 8) == 0) {
      flags = line + 8;
      break;
    }
  }
  std::fclose(f);
  return flags;
}

}  // namespace

// advise_huge_pages marks exactly the 2 MiB-aligned interior of its range for transparent huge
// pages (VmFlags "hg" in /proc/self/smaps), and the memory's contents are unchanged.
TEST(coreMemory, AdviseHugePagesMarksTheAlignedInteriorOnly) {
  constexpr std::size_t kHuge = std::size_t{2} << 20;
  Mapping m(3 * kHuge / kPage + 1);  // 3 huge pages and one page: at least 2 aligned huge pages inside
  {
    const Mapping probe(1);
    if (madvise(probe.p, kPage, MADV_HUGEPAGE) != 0 && errno == EINVAL) GTEST_SKIP() << "kernel without THP";
  }
  std::memset(m.p, 0x5a, 4 * kPage);
  const auto base = reinterpret_cast<std::uintptr_t>(m.p);
  const std::uintptr_t a = (base + 100 + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t z = (base + m.bytes) & ~(kHuge - 1);
  ASSERT_GE(z - a, kHuge);
  cg::advise_huge_pages(m.p + 100, m.bytes - 100);
  const auto hg = [](const std::string& f) { return f.find(" hg") != std::string::npos; };
  EXPECT_TRUE(hg(vm_flags_at(reinterpret_cast<void*>(a)))) << vm_flags_at(reinterpret_cast<void*>(a));
  EXPECT_TRUE(hg(vm_flags_at(reinterpret_cast<void*>(z - 1))));
  if (a > base) {
    EXPECT_FALSE(hg(vm_flags_at(reinterpret_cast<void*>(a - 1)))) << "below the aligned interior";
  }
  if (z < base + m.bytes) {
    EXPECT_FALSE(hg(vm_flags_at(reinterpret_cast<void*>(z)))) << "above the aligned interior";
  }
  for (std::size_t i = 0; i < 4 * kPage; ++i) ASSERT_EQ(static_cast<unsigned char>(m.p[i]), 0x5a) << i;
  cg::advise_huge_pages(nullptr, kHuge);  // no-op
}

namespace {
std::size_t g_filled = 0;
void count_and_populate(void* p, std::size_t bytes) {
  g_filled += bytes;
  cg::populate(p, bytes);
}
}  // namespace

// reserve_heap(96 MiB) after prefault_heap(8 MiB): fill() maps the other 88 MiB, and 60 MiB of
// allocations below the mmap threshold (twice prefault_heap's own 30 MiB reserve) find their
// pages mapped before anything writes them; a smaller request later maps nothing more, nor
// does one within what prefault_heap populated.
TEST(coreMemory, ReserveHeapLeavesMappedHeapForTheWorkingSet) {
  if (const char* why = heap_untestable()) GTEST_SKIP() << why;
  cg::prefault_heap(std::size_t{8} << 20);
  const std::size_t reserve = std::size_t{96} << 20;
  cg::reserve_heap(std::size_t{4} << 20, count_and_populate);
  EXPECT_EQ(g_filled, 0u) << "prefault_heap populated 8 MiB already";
  cg::reserve_heap(reserve, count_and_populate);
  EXPECT_EQ(g_filled, reserve - (std::size_t{8} << 20));
  std::vector<char*> blocks;
  std::size_t mapped = 0, pages = 0;
  const std::size_t bytes = std::size_t{6} << 20;
  for (int k = 0; k < 10; ++k) {
    char* p = static_cast<char*>(std::malloc(bytes));
    ASSERT_NE(p, nullptr);
    blocks.push_back(p);
    const auto [m, all] = resident_inside(p, bytes);
    mapped += m;
    pages += all;
  }
  EXPECT_EQ(mapped, pages) << mapped << " of " << pages << " pages mapped before the first write";
  for (char* p : blocks) std::free(p);
  const std::size_t before = g_filled;
  cg::reserve_heap(reserve / 2, count_and_populate);
  EXPECT_EQ(g_filled, before) << "a smaller request than an earlier one maps nothing";
}
