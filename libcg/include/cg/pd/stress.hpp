#pragma once
// The peridynamic stress tensor nu (Lehoucq & Silling, "Force flux and the peridynamic stress
// tensor", J. Mech. Phys. Solids 56 (2008) 1566, online 2007). With f(p, q) the pairwise force
// density that the material at p exerts on the material at q [F/L^(2d)], the force flux through a
// reference point x is
//   nu(x) = 1/2 ∫_S ∫_0^∞ ∫_0^∞ (y + z)^2 f(x + y m, x - z m) ⊗ m dz dy dΩ_m        [F/L^(d-1)]
// (m over the unit sphere S): the sum over the bonds whose reference segment crosses x. nu is a
// first Piola (reference, engineering) stress, tension positive: nu n is the force per unit
// reference area that the material on the side n points to exerts across the surface, and the
// total force on a subregion Q from the material outside is ∮_∂Q nu n dA.
//
// Discrete body (nodes I at reference x_I, volumes V_I): every model of the engine gives pairwise
// forces, one entry per interacting pair (I, J) (PairForces below): g_IJ, the force on I due to J
// per unit V_I V_J [E/L^(2d+1)] (on J: -g_IJ), and xi_IJ, the reference vector from I to J. Bond-
// based models: their bond force along the deformed bond; linear_tensor: f0 + C eta; statistical:
// 1/2 c_b N_m grad Phi_b / V_J per stencil node J_m of each family bond; LPS (state-based): the
// bond's T[x_I]<xi> - T[x_J]<-xi> (which depends on both dilatations). With the Dirac measure on
// the nodes, nu becomes a sum over bond segments; two regularizations are computed:
//   field form (force flux with a kernel psi, the Hardy form of cg-density applied to the PD bonds)
//     nu_psi(x) = sum_pairs V_I V_J g_IJ ⊗ xi_IJ B(x; I, J),
//     B(x; I, J) = ∫_0^1 psi(x - x_I - λ xi_IJ) dλ                              [1/L^3]
//     so that  div nu_psi(x) = sum_I V_I f_I psi(x - x_I)   (f_I the bond force density on I)
//     and ∮_∂Q nu_psi n dA = sum_I V_I f_I χ_psi(x_I), χ_psi the psi-smoothed indicator of Q:
//     the total bond force on the nodes in Q when no node is within the kernel reach of ∂Q;
//   node (virial) form
//     nu_I = 1/2 sum_J V_J g_IJ ⊗ xi_IJ                                           [E/L^d]
//     the kernel-free node value; sum_I V_I nu_I = sum_pairs V_I V_J g ⊗ xi. For a homogeneous
//     deformation y = F x of a periodic body it is the first Piola stress: the box average
//     sum_I V_I nu_I / Vol = d(U/Vol)/dF, U the strain energy (exact: U depends on F through the
//     bonds' Y = F xi only).
// Units: g in force per volume^2 (force = E/L), so nu comes out in E/L^d; multiply by nktv2p for
// the pressure units of the unit style (3D). Component (a, b) = row-major index 3a + b: a the
// force direction, b the reference direction. Contact, indenter, walls and body forces are not
// bond forces and are not in nu.
#include <array>
#include <cstdint>
#include <vector>

#include "cg/core/geometry.hpp"
#include "cg/density/kernel.hpp"

namespace cg::pd {

struct PairForces {
  std::vector<std::uint32_t> i, j;  // node indices (i != j)
  std::vector<double> g;            // 3 per pair: force on i due to j per unit V_i V_j [E/L^(2d+1)]
  std::vector<double> xi;           // 3 per pair: reference vector from i to j (its periodic image) [L]
  std::size_t size() const { return i.size(); }
  void add(std::size_t a, std::size_t b, const double gv[3], const double xv[3]) {
    i.push_back(static_cast<std::uint32_t>(a));
    j.push_back(static_cast<std::uint32_t>(b));
    g.insert(g.end(), gv, gv + 3);
    xi.insert(xi.end(), xv, xv + 3);
  }
};

// f_I = sum over the pairs of I of V_J g (the bond force density on each node, 3N) [E/L^(d+1)].
std::vector<double> pair_force_density(const PairForces& p, const double* vol, std::size_t n);

// Node form nu_I (9 per node, row-major) [E/L^d].
std::vector<double> node_stress(const PairForces& p, const double* vol, std::size_t n);

// Field form at sampling points (9 per point, row-major) [E/L^3], 3D reference configuration.
// `box` gives the periodic images (periodic axes of an orthogonal box); a segment's B is summed
// over the images of each point. grid_normalize: each pair's B is rescaled so that its sum over
// the grid times the cell volume is exactly 1 (as cg-density's default; grids only), so the grid
// average of nu_psi is sum_pairs V V g ⊗ xi / Vol exactly.
struct StressGrid {
  std::array<int, 3> shape{0, 0, 0};  // points at the box's fractional ((i+1/2)/n0, (j+1/2)/n1, (k+1/2)/n2), i slowest
  Box box;
  std::size_t size() const { return static_cast<std::size_t>(shape[0]) * shape[1] * shape[2]; }
  std::array<double, 3> point(std::size_t g) const;
};
std::vector<double> stress_field_grid(const PairForces& p, const double* x0, const double* vol, const StressGrid& grid,
                                      const density::Kernel& kernel, bool grid_normalize);
std::vector<double> stress_field_points(const PairForces& p, const double* x0, const double* vol,
                                        const std::vector<std::array<double, 3>>& points, const Box& box,
                                        const density::Kernel& kernel);

// Symmetric part of a row-major 3x3 as 6 components (xx yy zz xy xz yz), scaled.
std::array<double, 6> sym6(const double* m9, double scale = 1.0);

}  // namespace cg::pd
