#pragma once
// PD micromodulus tables of a body's bonds (any body with bonds: atomistic, grid, EAM), from the
// linearized bond micropotential per unit volume squared (docs/schemas/body.md)
//   w_IJ(eta) ~ f0 . eta + 1/2 eta^T C eta,   U = 1/2 sum_I V_I sum_J V_J w_IJ            [E]
// with C [E/L^(2d+2)], f0 [E/L^(2d+1)], and the central micromodulus c = |xi| e^T C e
// (e = xi/|xi|, [E/L^(2d+1)], what a PMB-type engine uses per bond: cg-pd's pmb_bond).
//   by = "vector": one row per class of directed entries equal in (V_I, V_J, xi, C, f0) within
//     `tolerance` relative to the largest magnitude of each quantity in the body (a periodic
//     crystal or grid body has one class per bond vector); values are the class means. The rows
//     give back every homogeneous linear energy exactly:
//       U_lin(H) = 1/2 sum_rows count V_I V_J [f0 . H xi + 1/2 (H xi)^T C (H xi)].
//   by = "length": one row per shell of equal |xi| (same tolerance): directed entries, the sum of
//     V_I V_J, and c averaged with weights V_I V_J, with its minimum and maximum (a radial
//     micromodulus function c(|xi|), exact only where the body is isotropic shell by shell).
#include <array>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "cg/body/body.hpp"

namespace cg::exporter {

struct MicromodulusClass {
  std::size_t count = 0;       // directed entries
  double vi = 0, vj = 0;       // V_I, V_J [L^d]
  std::array<double, 3> xi{};  // [L]
  double length = 0;           // |xi| [L]
  double c = 0;                // |xi| e^T C e [E/L^(2d+1)]
  std::array<double, 6> C{};   // xx yy zz xy xz yz [E/L^(2d+2)]
  std::array<double, 3> f0{};  // [E/L^(2d+1)]
};

struct MicromodulusShell {
  double length = 0;                        // |xi| [L]
  std::size_t count = 0;                    // directed entries
  double vv = 0;                            // sum of V_I V_J [L^(2d)]
  double c_mean = 0, c_min = 0, c_max = 0;  // [E/L^(2d+1)]
};

// Central micromodulus of bond entry k: |xi| e^T C e.
double central_micromodulus(const body::Body& b, std::size_t k);

std::vector<MicromodulusClass> micromodulus_classes(const body::Body& b, double tolerance = 1e-9);
std::vector<MicromodulusShell> micromodulus_shells(const body::Body& b, double tolerance = 1e-9);

// CSV (comment lines from `header` and a units line first, then the column line).
//   vector: class,count,volume_i,volume_j,xi_x,xi_y,xi_z,length,c,C_xx,C_yy,C_zz,C_xy,C_xz,C_yz,f0_x,f0_y,f0_z
//   length: shell,length,count,vv,c_mean,c_min,c_max
void write_micromodulus_classes(std::ostream& o, const body::Body& b, const std::vector<MicromodulusClass>& rows,
                                const std::string& header);
void write_micromodulus_shells(std::ostream& o, const body::Body& b, const std::vector<MicromodulusShell>& rows,
                               const std::string& header);

}  // namespace cg::exporter
