#pragma once
// Peridynamic bonds: every pair of nodes with reference distance |xi| = |x0_j - x0_i| <= delta
// (horizon, length) as LAMMPS fix PERI_NEIGH builds them, stored directed in CSR form
// (i->j and j->i both present; the force on node i is gathered from its own row, so the bond
// loop is race-free under OpenMP). Per directed bond: partner j (int32), r0 = |xi| (double),
// broken flag (uint8): 13 bytes. Per-bond micromodulus or force-table family when a body.h5
// supplies them.
// Partial volume (LAMMPS): V_j is scaled by beta(r0) = 1 for r0 < delta - lc/2 and falls
// linearly to 1/2 at r0 = delta: beta = 1 - (r0 - delta + lc/2)/lc for |r0 - delta| <= lc/2.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "cg/pd/body.hpp"

namespace cg::pd {

// Loops over fewer nodes than this run on one thread (OpenMP start-up and barriers cost more
// than they save on small bodies, and much more on a loaded machine).
inline constexpr std::size_t kOmpMinNodes = 2048;

struct Bonds {
  std::vector<std::int64_t> offsets;   // N+1
  std::vector<std::int32_t> partner;   // nnz
  std::vector<double> r0;              // nnz, reference length (length)
  std::vector<std::uint8_t> broken;    // nnz, 1 = broken
  std::vector<double> micromodulus;    // nnz or empty (per-bond c from body.h5)
  std::vector<std::int32_t> family;    // nnz or empty (force table of the bond)
  std::size_t nodes() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  std::size_t size() const { return partner.size(); }
  std::size_t broken_count() const;    // directed broken bonds
  std::size_t bytes() const;
};

inline double partial_volume_scale(double r0, double delta, double half_lc) {
  // Same expression as LAMMPS PERI (so results agree to round-off).
  if (std::abs(r0 - delta) <= half_lc)
    return (-1.0 / (2 * half_lc)) * r0 + (1.0 + ((delta - half_lc) / (2 * half_lc)));
  return 1.0;
}

// Minimum-image helper for bodies periodic along some axes (box lengths fixed or scaled).
struct Periodicity {
  bool any = false;
  bool p[3] = {false, false, false};
  double len[3] = {0, 0, 0};
  void apply(double& dx, double& dy, double& dz) const {
    if (p[0]) dx -= len[0] * std::round(dx / len[0]);
    if (p[1]) dy -= len[1] * std::round(dy / len[1]);
    if (p[2]) dz -= len[2] * std::round(dz / len[2]);
  }
};
Periodicity periodicity(const Box& box);

// Builds the bond list with a cell list over x0. Throws cg::Error when delta is below the
// nearest-node distance (no bonds) or a periodic box is shorter than 2 delta.
Bonds build_bonds(const Body& b, double delta);
// Uses the body's own CSR bonds (body.h5), computing r0 from x0.
Bonds bonds_from_body(const Body& b);

// Pre-crack: breaks every bond whose reference segment x0_i -> x0_j crosses the planar
// rectangle {p0 + a u + b w : 0 <= a, b <= 1} (u, w edge vectors). Returns directed bonds cut.
std::size_t precrack(Bonds& bonds, const Body& b, const double p0[3], const double u[3], const double w[3]);

// Damage per node (LAMMPS compute damage/atom): 1 - sum_unbroken V_j / sum_all V_j.
std::vector<double> damage(const Bonds& bonds, const Body& b);

}  // namespace cg::pd
