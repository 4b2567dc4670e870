#pragma once
// Private to libcg/pd: the hot bond loops, compiled twice (generic x86-64 and AVX2+FMA, see
// kernels_generic.cpp / kernels_avx2.cpp) and chosen at run time by the CPU's features.
#include <cstdint>
#include <vector>

#include "cg/pd/model.hpp"

namespace cg::pd::kernels {

struct TableData {
  const std::vector<std::vector<double>>* s = nullptr;  // stretch samples per family
  const std::vector<std::vector<double>>* f = nullptr;  // force per family
  const std::vector<std::vector<double>>* w = nullptr;  // integral of f from 0 at each sample
  const std::int32_t* family = nullptr;                 // per bond, or null (family 0)
};

struct LpsData {
  double K = 0, G = 0;
  bool inverse = true;
  const double* m = nullptr;  // weighted volume per node
  double* theta = nullptr;    // dilatation per node (written)
};

struct Table {
  void (*pmb)(double c, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&);
  void (*pmb_per_bond)(const double* c, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&);
  void (*table)(const TableData&, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&);
  void (*lps)(const LpsData&, double delta, const Failure&, Bonds&, const ForceInput&, ForceOutput&);
  const char* isa;
};

const Table& generic();
const Table& avx2();  // only call when the CPU has AVX2 and FMA
// The best table for this CPU (CG_PD_ISA=generic in the environment forces the generic one).
const Table& best();

}  // namespace cg::pd::kernels
