#pragma once
// Process memory set-up for the tools.
//
// First-touch page faults are expensive on virtual machines (measured ~11 us per 4 KiB page on
// the 2-core development VM, against ~1 us per page when the kernel populates a range in one
// call), and a tool run touches its memory once: the bond arrays, HDF5's caches and buffers,
// the node arrays. prefault_heap() keeps allocations below 32 MiB in malloc's main heap, asks
// that freed memory is not returned to the system below 64 MiB, extends the heap by 30 MiB
// marked for transparent huge pages (MADV_HUGEPAGE: one fault per 2 MiB where the kernel's THP
// mode is "madvise" or "always", as glibc's glibc.malloc.hugetlb=1 tunable would), and populates
// `bytes` of it in one madvise(MADV_POPULATE_WRITE) call, so the first MiB a tool allocates
// are already mapped and the next ones fault cheaply. Larger allocations still come from fresh
// mappings (populate() below advises them the same way). Best effort: without THP or
// MADV_POPULATE_WRITE (Linux < 5.14) it only sets the malloc thresholds. The reserve is address
// space, not memory: pages count in the RSS once touched (in 2 MiB steps inside it).
#include <cstddef>
#include <string>

namespace cg {

void prefault_heap(std::size_t bytes);
// Maps the whole pages inside [p, p + bytes) in one call (MADV_POPULATE_WRITE), for a large
// buffer about to be written once (e.g. after std::vector::reserve), huge pages advised first.
// Best effort, as above.
void populate(void* p, std::size_t bytes);
// madvise(MADV_HUGEPAGE) on the 2 MiB-aligned part of [p, p + bytes). Best effort.
void advise_huge_pages(void* p, std::size_t bytes);
// After prefault_heap() (else nothing): grows the main heap, marked for transparent huge
// pages, until `bytes` of it have been mapped in all (prefault_heap's populated part counts; at
// most 1 GiB; a request no larger than what is mapped already does nothing): fill() maps the new
// part (populate(), or a parallel form of it), which then returns to the heap's top and is kept
// (the trim threshold raised past it). The next `bytes` of allocations below 32 MiB reuse mapped
// pages instead of faulting one 4 KiB page at a time. For a tool that learns its working set
// from its input (cg-pd: the node count of its body).
void reserve_heap(std::size_t bytes, void (*fill)(void*, std::size_t) = populate);

// This machine's physical memory [bytes] (sysconf).
double physical_memory();
// The check before allocating what a file or a key claims: throws cg::Error
// "where: what needs X GiB, more than this machine's memory (Y GiB)" when bytes > physical_memory().
void check_fits_in_memory(double bytes, const std::string& where, const std::string& what);

}  // namespace cg
