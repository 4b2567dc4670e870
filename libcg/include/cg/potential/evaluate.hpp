#pragma once
// Energy, forces and virial of a configuration, and the central pair-force decomposition.
//   E = sum_i F_i(rho_i) + sum_pairs phi(r)           [E]   (F = 0 for pair potentials)
//   g_ab = dE/dr_ab = phi'(r) + F'(rho_a) rho_{b->a}'(r) + F'(rho_b) rho_{a->b}'(r)   [E/L]
//   force on a from b: f_ab = -g_ab (x_a - x_b)/r
//   virial W = sum_pairs (x_a - x_b) ⊗ f_ab = -sum_pairs g_ab d ⊗ d / r   [E]
//   (LAMMPS' pressure of a static configuration is P = W nktv2p / V; the virial stress is -P.)
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "cg/potential/neighbours.hpp"
#include "cg/potential/potential.hpp"

namespace cg::potential {

struct Evaluation {
  double energy = 0;                                 // total potential energy [E]
  std::vector<double> energy_atom;                   // per-atom share [E]
  std::vector<double> force;                         // 3N [E/L]
  Eigen::Matrix3d virial = Eigen::Matrix3d::Zero();  // [E]
  std::vector<double> rho, fp;                       // EAM density and F'(rho) per atom (empty otherwise)
  std::vector<double> dedr;                          // g_ab per neighbour-list entry [E/L]
};

// species: LAMMPS types (1-based) per atom.
Evaluation evaluate(const Potential& pot, const NeighbourList& nl, const std::vector<std::int32_t>& species);

}  // namespace cg::potential
