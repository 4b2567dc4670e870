#pragma once
// Memory set-up of the PD engine's large arrays (cg/core/memory.hpp for the why).
#include <cstddef>
#include <vector>

namespace cg::pd {

// populate() (cg/core/memory.hpp) of [p, p + bytes) on every OpenMP thread, in pieces of 8 MiB
// at 2 MiB boundaries: a fresh page costs this VM about as much as zeroing it on the host, and
// the host does that work for each vCPU separately.
void populate_parallel(void* p, std::size_t bytes);
// v.resize(n) of an empty vector with its storage populated first (populate_parallel): a large
// array written once, then, faults no page one by one.
template <class T>
void resize_populated(std::vector<T>& v, std::size_t n) {
  v.reserve(n);
  populate_parallel(v.data(), n * sizeof(T));
  v.resize(n);
}

// Heap for a body of `nodes` nodes, reserved (cg::reserve_heap) and mapped on every thread.
// NodeHeap::body: the body's arrays as a reader fills them (~100 B per node); NodeHeap::engine:
// those and the engine's node arrays, the bond kernels' windows and trajectory frames (~700 B
// per node measured on a 216,000-node periodic block). The engine's share is reserved after the
// bond search: malloc serves a request from free heap before mapping it, so the bond arrays,
// reserved earlier, would take it (they are populated where they are allocated, build_bonds).
// At most 384 MiB: malloc maps arrays of 32 MiB and more apart from the heap.
enum class NodeHeap { body, engine };
void reserve_node_heap(std::size_t nodes, NodeHeap what);

}  // namespace cg::pd
