// The bond loops compiled for AVX-512 (F, DQ, VL; 512-bit vectors) x86-64 (see kernels.hpp).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#pragma GCC target("avx2,fma,avx512f,avx512dq,avx512vl,avx512cd,avx512bw")
// GCC 12's AVX-512 intrinsics build their "undefined" operand from a self-initialised variable
// (`__m512d __Y = __Y;`, GCC bug 105593, fixed in GCC 13), which -W(maybe-)uninitialized report
// at every inlined use of _mm512_unpacklo_pd, _mm512_sqrt_pd, ...: silenced for this file only.
#if !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif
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
namespace avx512_isa {
#define CG_PD_VEC256 1       // 256-bit intrinsics in bond_kernels.inc (#pragma GCC target defines no __AVX2__)
#define CG_PD_AVX512_ROWS 1  // the 512-bit PMB row (pmb_row_avx512.inc)
// clang ignores #pragma GCC target: it gives the bond loops (every function from here to the
// pop; the headers above stay untargeted) the same instruction set by attribute.
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma,avx512f,avx512dq,avx512vl,avx512cd,avx512bw"))), \
                             apply_to = function)
#endif
#include "bond_kernels.inc"
#if defined(__clang__)
#pragma clang attribute pop
#endif
#undef CG_PD_AVX512_ROWS
#undef CG_PD_VEC256
}  // namespace avx512_isa

const Table& avx512() {
  static const Table t{&avx512_isa::pmb_entry,
                       &avx512_isa::pmb_per_bond_entry,
                       &avx512_isa::table_entry,
                       &avx512_isa::lps_entry,
                       &avx512_isa::tensor_entry,
                       &avx512_isa::contact_entry,
                       "avx512"};
  return t;
}

}  // namespace cg::pd::kernels
