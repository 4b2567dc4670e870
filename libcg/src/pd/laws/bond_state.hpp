#pragma once
// What a central bond law sees of one bond (stored once, nodes i < j, see cg/pd/bonds.hpp), and
// what it returns. A law is a small struct with two const members, each inlined into the
// vectorized bond loop of bond_kernels.inc (compiled for every instruction set from that one
// source):
//   BondPair force(const BondState&)   force densities per unit V_i V_j along the deformed bond:
//                                      .i acts on node i, .j on node j (f_i += -.i V_j e,
//                                      f_j += .j V_i e, e = (y_i - y_j)/r)  [E/L^(2d+1)]
//   BondPair energy(const BondState&)  micropotential shares: W_i += .i V_j, W_j += .j V_i  [E/L^(2d)]
// Laws live in this folder, one header each; a model (models.cpp) owns the law's data.
#include <cstddef>

// Every law member is forced inline: the bond loop vectorizes only when its whole body is
// visible (GCC's heuristics left LPS's force out of line: 2x slower).
#define CG_PD_LAW __attribute__((always_inline))

namespace cg::pd::kernels {

struct BondState {
  std::size_t k = 0;  // index of the stored bond
  std::size_t i = 0;  // its lower node
  std::size_t j = 0;  // its upper node
  double s = 0;       // stretch (r - r0) / r0
  double dr = 0;      // extension r - r0 [L]
  double r0 = 0;      // reference length |xi| [L]
  double ir0 = 0;     // 1 / r0 [1/L]
  double beta = 1;    // LAMMPS' partial-volume factor of the bond
};

struct BondPair {
  double i = 0, j = 0;
};

}  // namespace cg::pd::kernels
