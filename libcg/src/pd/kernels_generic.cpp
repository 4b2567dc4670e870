// The bond loops compiled for generic x86-64 (see kernels.hpp).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <immintrin.h>
#include <limits>

#include <omp.h>

#include "kernels.hpp"

namespace cg::pd::kernels {
namespace generic_isa {
#include "bond_kernels.inc"
}  // namespace generic_isa

const Table& generic() {
  static const Table t{&generic_isa::pmb_entry, &generic_isa::pmb_per_bond_entry, &generic_isa::table_entry, &generic_isa::lps_entry, &generic_isa::tensor_entry, &generic_isa::contact_entry, "generic"};
  return t;
}

const Table& best() {
  static const Table& t = [] () -> const Table& {
    const char* e = std::getenv("CG_PD_ISA");
    if (e && std::strcmp(e, "generic") == 0) return generic();
    __builtin_cpu_init();
    const bool has_avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    if (e && std::strcmp(e, "avx2") == 0 && has_avx2) return avx2();
    if (has_avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl"))
      return avx512();
    if (has_avx2) return avx2();
    return generic();
  }();
  return t;
}

}  // namespace cg::pd::kernels
