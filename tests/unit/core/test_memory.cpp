// cg/core/memory.hpp: populating pages is a pure performance measure; it must never change what
// the memory holds, and the heap stays usable after prefault_heap.
#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>
#include <vector>

#include "cg/core/memory.hpp"

TEST(coreMemory, PopulateKeepsContentsAndFreshPagesReadZero) {
  // Written data (a range not aligned to pages at either end) is unchanged.
  std::vector<std::uint32_t> v(1 << 20);
  std::iota(v.begin(), v.end(), 7u);
  cg::populate(reinterpret_cast<char*>(v.data()) + 123, v.size() * sizeof(std::uint32_t) - 500);
  for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(v[i], static_cast<std::uint32_t>(i + 7)) << i;
  // Reserved, populated, then value-initialized memory reads zero.
  std::vector<double> w;
  w.reserve(1 << 19);
  cg::populate(w.data(), w.capacity() * sizeof(double));
  w.resize(1 << 19);
  for (double x : w) ASSERT_EQ(x, 0.0);
  cg::populate(nullptr, 4096);  // no-op
  cg::populate(v.data(), 0);    // no-op
}

TEST(coreMemory, HeapUsableAfterPrefault) {
  cg::prefault_heap(std::size_t{4} << 20);
  std::vector<std::vector<double>> blocks;
  for (int k = 0; k < 64; ++k) blocks.emplace_back(std::size_t{1} << (10 + k % 12), static_cast<double>(k));
  for (int k = 0; k < 64; ++k) {
    ASSERT_EQ(blocks[static_cast<std::size_t>(k)].size(), std::size_t{1} << (10 + k % 12));
    for (double x : blocks[static_cast<std::size_t>(k)]) ASSERT_EQ(x, static_cast<double>(k));
  }
}
