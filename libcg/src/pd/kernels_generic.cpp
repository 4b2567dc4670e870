// The bond loops compiled for generic x86-64 (see kernels.hpp).
#pragma GCC optimize("no-math-errno", "no-trapping-math")
#include <immintrin.h>
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include <omp.h>

#include "cg/core/error.hpp"
#include "kernels.hpp"

namespace cg::pd::kernels {
namespace generic_isa {
#include "bond_kernels.inc"
}  // namespace generic_isa

const Table& generic() {
  static const Table t{&generic_isa::pmb_entry,
                       &generic_isa::pmb_per_bond_entry,
                       &generic_isa::table_entry,
                       &generic_isa::lps_entry,
                       &generic_isa::tensor_entry,
                       &generic_isa::contact_entry,
                       "generic"};
  return t;
}

namespace {
bool has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
bool has_avx512() {
  return has_avx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl");
}
const Table* chosen() {
  const char* e = std::getenv("CG_PD_ISA");
  if (e && std::strcmp(e, "generic") == 0) return &generic();
  if (e && std::strcmp(e, "avx2") == 0 && has_avx2()) return &avx2();
  if (has_avx512()) return &avx512();
  if (has_avx2()) return &avx2();
  return &generic();
}
const Table* g_table = nullptr;
}  // namespace

const Table& best() {
  if (g_table == nullptr) g_table = chosen();
  return *g_table;
}

}  // namespace cg::pd::kernels

namespace cg::pd {

std::vector<std::string> kernel_isas() {
  std::vector<std::string> v{"generic"};
  if (kernels::has_avx2()) v.push_back("avx2");
  if (kernels::has_avx512()) v.push_back("avx512");
  return v;
}

void use_kernel_isa(const std::string& name) {
  const auto v = kernel_isas();
  if (std::find(v.begin(), v.end(), name) == v.end())
    throw UsageError("kernel instruction set '" + name + "' is not available on this CPU");
  kernels::g_table = name == "generic" ? &kernels::generic() : name == "avx2" ? &kernels::avx2() : &kernels::avx512();
}

std::string kernel_isa() { return kernels::best().isa; }

}  // namespace cg::pd
