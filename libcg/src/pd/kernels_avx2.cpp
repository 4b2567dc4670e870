// The bond loops compiled for avx2 x86-64 (see kernels.hpp).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#pragma GCC target("avx2,fma")
#include <immintrin.h>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <omp.h>

#include "kernels.hpp"

namespace cg::pd::kernels {
namespace avx2_isa {
#define CG_PD_VEC256 1  // 256-bit intrinsics in bond_kernels.inc (#pragma GCC target defines no __AVX2__)
// clang ignores #pragma GCC target: it gives the bond loops (every function from here to the
// pop; the headers above stay untargeted) the same instruction set by attribute.
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#endif
#include "bond_kernels.inc"
#if defined(__clang__)
#pragma clang attribute pop
#endif
#undef CG_PD_VEC256
}  // namespace avx2_isa

const Table& avx2() {
  static const Table t{&avx2_isa::pmb_entry,
                       &avx2_isa::pmb_per_bond_entry,
                       &avx2_isa::table_entry,
                       &avx2_isa::lps_entry,
                       &avx2_isa::tensor_entry,
                       &avx2_isa::contact_entry,
                       "avx2"};
  return t;
}

}  // namespace cg::pd::kernels
