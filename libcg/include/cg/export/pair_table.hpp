#pragma once
// LAMMPS pair_style table files from a body whose bonds are pair micropotentials of distance
// alone: the bonds of an atomistic pair body carry their family bond in full, with the node-pair
// energy of the bond of node I (docs/schemas/body.md)
//   E_IJ(r) = V_I c_b Phi_b(s_b r e),  Phi_b(y) = E_Z[phi_{t_i t_j}(|y + Z|)],  Z ~ N(0, S_b)   [E]
// (V_I c_b = 1 for cg-body's atomistic bodies, so the pair energy of a pair, the mean of its two
// entries, is E(r) itself).
//   T = 0 (S_b = 0): E(r) = V_I c_b phi(s_b r), exact.
//   T > 0: central only when S_b = s^2 I (isotropic); the table then holds the body's
//     Gauss-Hermite rule with its quadrature axes along the bond (e, e1, e2):
//       E(r) = V_I c_b sum_abc w_a w_b w_c phi(|(s_b r + s z_a) e + s z_b e1 + s z_c e2|)
//     (the body evaluates the same rule on the eigenvectors of S_b, whatever their orientation:
//     equal for bonds along an axis, a quadrature difference otherwise).
//     covariance = "exact" refuses an S_b that is not s^2 I or differs within a type pair (relative
//     tolerance); "isotropic_mean" takes s^2 = mean of tr(S_b)/3 over the type pair's bonds and
//     reports the largest deviation max |S_b - s^2 I| / s^2.
// One table per pair of LAMMPS types (ti <= tj), every bond of the pair class must share V_I c_b,
// s_b and S_b. LAMMPS applies a table to every pair closer than its r_hi, so the body's bonds must
// be exactly those pairs (checked with a neighbour search; cg-body bonds every pair within the
// horizon). Refused: EAM bodies (linearized multibody bonds), grid bodies (linear sub-bonds),
// chain potentials (their springs are not "every pair within the cutoff").
// Rows: N points uniform in r^2 from r_lo to r_hi (LAMMPS' RSQ), r_hi = min(horizon, cutoff of
// Phi); columns r [L], E [E], F = -dE/dr [E/L]. LAMMPS: pair_style table spline|linear N with the
// same N; its own table then has its points at the file's (one spline or linear interpolation in
// r^2, no resampling).
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "cg/body/body.hpp"

namespace cg::exporter {

struct PairTableOptions {
  int points = 20000;                    // N
  double inner = 0;                      // r_lo [L]; 0: half the shortest bond
  std::string interpolation = "spline";  // LAMMPS pair_style table style: spline | linear
  std::string covariance = "exact";      // exact | isotropic_mean (T > 0 bodies)
  double tolerance = 1e-9;               // relative: equal weights, scales, covariances
  int quadrature = 5;                    // Gauss-Hermite points per direction (as the body's)
};

struct PairTable {
  std::int32_t ti = 1, tj = 1;      // LAMMPS types, ti <= tj
  std::string keyword;              // section name, "PAIR_<ti>_<tj>"
  std::size_t entries = 0;          // directed bond entries of the class
  double weight = 1;                // V_I c_b
  double scale = 1;                 // s_b
  double variance = 0;              // s^2 [L^2] (0: T = 0)
  double covariance_deviation = 0;  // max |S_b - s^2 I|_max / s^2 over the class
  double lo = 0, hi = 0;            // r_lo, r_hi [L] (the file's RSQ range and the pair cutoff)
  std::vector<double> r, e, f;      // rows: r [L], E [E], -dE/dr [E/L]
};

struct PairTables {
  std::string units;
  int ntypes = 1;
  int points = 0;
  double inner = 0, cutoff = 0;  // r_lo, r_hi [L]
  std::string interpolation;
  std::vector<PairTable> tables;  // every type pair (ti <= tj) present in the body's bonds
  // LAMMPS input lines: "pair_style table <style> N" and one "pair_coeff ti tj <file> <kw> <rc>".
  std::string commands(const std::string& table_file) const;
};

PairTables pair_tables(const body::Body& b, const PairTableOptions& opt = {});
// The table file (after `header`, comment lines): sections "<keyword>\nN <n> RSQ <lo> <hi>\n\n"
// and rows "i r E F", all numbers with 17 significant digits.
void write_pair_tables(std::ostream& o, const PairTables& t, const std::string& header);

}  // namespace cg::exporter
