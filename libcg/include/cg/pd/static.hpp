#pragma once
// Quasi-static equilibrium of a PD body: the minimum of its energy (bonds, contact, indenter,
// walls, body forces) under its boundary groups (fixed nodes stay at x0, displacement groups at
// x0 + value), found with FIRE (Bitzek, Koskinen, Gähler, Moseler and Gumbsch, PRL 97 (2006)
// 170201): velocity Verlet steps of the engine, after each the free velocities are mixed toward
// the force, v <- (1 - alpha) v + alpha |v| F/|F| (F = V f over the free nodes, global norms);
// while P = F.v > 0 for more than N_min = 5 steps dt grows by 1.1 (up to dt_max) and alpha decays
// by 0.99; when P <= 0 the free velocities are zeroed, dt halves and alpha returns to 0.1.
// Converged when the largest force density on a free node is at most the tolerance
//   max_i |f_i| <= force_tolerance                                          [F/L^3 = E/L^4]
// (default: relative_tolerance x max_i k_i lc, k_i the node stiffness sum_j C_ij V_j of the
// stable-step estimate, i.e. the force density of a displacement of relative_tolerance lattice
// spacings of one node; relative_tolerance default 1e-10).
// Needs ensemble nve, no prescribed velocities, no displacement ramps and a resting indenter
// (time plays no part in a static problem).
#include <cstdint>

#include "cg/pd/simulation.hpp"

namespace cg::pd {

struct StaticOptions {
  double force_tolerance = 0;  // absolute [F/L^3]; 0: relative_tolerance x k_max lc
  double relative_tolerance = 1e-10;
  std::int64_t max_iterations = 200000;
  double dt_max_factor = 1.0;  // dt_max = factor x the stable step estimate (dt starts at 0.2 of it)
};

struct StaticResult {
  bool converged = false;
  std::int64_t iterations = 0;
  double max_force = 0;  // largest force density on a free node at the end [F/L^3]
  double tolerance = 0;  // the absolute tolerance used [F/L^3]
};

// Refuses (cg::UsageError) the options a static problem cannot have (see above).
void check_static(const Simulation& sim);
// Largest |f_i| over the free nodes [F/L^3].
double max_free_force(const Simulation& sim);
// FIRE from the current state; leaves the simulation at the minimum found with v = 0 and the
// time step it had. Does not throw when not converged (see StaticResult::converged).
StaticResult minimize_fire(Simulation& sim, const StaticOptions& opt);

}  // namespace cg::pd
