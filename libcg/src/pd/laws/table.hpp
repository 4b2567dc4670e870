#pragma once
// Tabulated bond force f(s) (model table): piecewise linear between the samples of the bond's
// family (linear extrapolation outside), micropotential r0 int_0^s f ds' (halved per end).
#include <algorithm>
#include <cstdint>
#include <vector>

#include "bond_state.hpp"

namespace cg::pd::kernels {

struct TableData {
  const std::vector<std::vector<double>>* s = nullptr;  // stretch samples per family
  const std::vector<std::vector<double>>* f = nullptr;  // force per family
  const std::vector<std::vector<double>>* w = nullptr;  // integral of f from 0 at each sample
  const std::int32_t* family = nullptr;                 // 2 per bond (i->j, j->i), or null (family 0)
};

struct TableBond {
  const std::vector<std::vector<double>>* s;
  const std::vector<std::vector<double>>* f;
  const std::vector<std::vector<double>>* w;  // cumulative integral of f ds
  const std::int32_t* family;                 // 2 per bond, may be null
  explicit TableBond(const TableData& t) : s(t.s), f(t.f), w(t.w), family(t.family) {}
  static std::size_t seg(const std::vector<double>& ss, double x) {
    auto it = std::upper_bound(ss.begin(), ss.end(), x);
    std::size_t q = static_cast<std::size_t>(it - ss.begin());
    return std::clamp<std::size_t>(q, 1, ss.size() - 1) - 1;
  }
  double f_of(std::size_t fam, double x) const {
    const auto& ss = (*s)[fam];
    const auto& ff = (*f)[fam];
    const std::size_t q = seg(ss, x);
    const double t = (x - ss[q]) / (ss[q + 1] - ss[q]);
    return ff[q] + t * (ff[q + 1] - ff[q]);
  }
  double w_of(std::size_t fam, double x, double r0) const {
    const auto& ss = (*s)[fam];
    const auto& ff = (*f)[fam];
    const auto& ww = (*w)[fam];
    const std::size_t q = seg(ss, x);
    const double h = x - ss[q];
    const double slope = (ff[q + 1] - ff[q]) / (ss[q + 1] - ss[q]);
    return r0 * (ww[q] + ff[q] * h + 0.5 * slope * h * h);
  }
  std::size_t fam(std::size_t k, int d) const {
    return family ? static_cast<std::size_t>(family[2 * k + static_cast<std::size_t>(d)]) : 0;
  }
  CG_PD_LAW BondPair force(BondState b) const {
    const std::size_t fi = fam(b.k, 0), fj = fam(b.k, 1);
    const double ci = f_of(fi, b.s) * b.beta;
    return {ci, fj == fi ? ci : f_of(fj, b.s) * b.beta};
  }
  CG_PD_LAW BondPair energy(BondState b) const {
    return {0.5 * w_of(fam(b.k, 0), b.s, b.r0) * b.beta, 0.5 * w_of(fam(b.k, 1), b.s, b.r0) * b.beta};
  }
};

}  // namespace cg::pd::kernels
