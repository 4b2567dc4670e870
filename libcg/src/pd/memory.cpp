#include "memory.hpp"

#include <algorithm>
#include <cstdint>

#include "cg/core/memory.hpp"

namespace cg::pd {

void populate_parallel(void* p, std::size_t bytes) {
  constexpr std::uintptr_t huge = std::uintptr_t{2} << 20, piece = std::uintptr_t{8} << 20;
  const auto a = reinterpret_cast<std::uintptr_t>(p), z = a + bytes;
  const auto m = static_cast<std::int64_t>(bytes / piece + 1);
  auto edge = [&](std::int64_t k) {
    return k == 0 ? a : std::min(z, (a + static_cast<std::uintptr_t>(k) * piece + huge - 1) & ~(huge - 1));
  };
  advise_huge_pages(p, bytes);
#pragma omp parallel for schedule(dynamic) if (m > 1)
  for (std::int64_t k = 0; k < m; ++k)
    if (edge(k + 1) > edge(k)) populate(reinterpret_cast<void*>(edge(k)), edge(k + 1) - edge(k));
}

void reserve_node_heap(std::size_t nodes, NodeHeap what) {
  constexpr std::size_t kBody = 128, kEngine = 640;  // bytes per node
  // Arrays of 32 MiB and more are mapped by malloc apart from the heap (at ~1M nodes the
  // per-thread windows, at ~1.4M the coordinate arrays): of a 1M-node block's 640 MB, ~420 MB
  // are heap; more would only be resident and unused.
  constexpr std::size_t kCap = std::size_t{384} << 20;
  reserve_heap(std::min(kCap, (what == NodeHeap::body ? kBody : kEngine) * nodes), populate_parallel);
}

}  // namespace cg::pd
