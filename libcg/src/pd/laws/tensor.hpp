#pragma once
// Linearized tensor bonds (model linear_tensor): per stored bond a class index into a table
// of kTensorStride columns (column k of class c at table[k * classes + c]): xi x y z [L], f0 x y
// z [E/L^(2d+1)], C xx yy zz xy xz yz [E/L^(2d+2)] (the symmetrized data of the bond's two
// directed entries, cg/pd/model.hpp). Columns, not rows: each load is then a plain gather
// base[class], which GCC vectorizes (a group of 12 interleaved values per class it does not).
// Bond I -> J of class t, eta = d - xi (d the current vector from I to J):
//   g = f0 + C eta: the force density per V_I V_J on I (f_I += V_J g, f_J -= V_I g);
//   w = f0.eta + 1/2 eta.C eta = 1/2 (f0 + g).eta: the micropotential (W_I += 1/2 V_J w).
#include <cstdint>

#include "bond_state.hpp"

namespace cg::pd::kernels {

inline constexpr std::int64_t kTensorStride = 12;

struct TensorData {
  const std::int32_t* cls = nullptr;
  const double* table = nullptr;
  std::int64_t classes = 0;
  double horizon = 0;        // the longest bond (for RowArgs; no partial volumes)
  bool f0_in_nodes = false;  // f0 summed per node by the model (force passes without energies)
};

// One class's data, loaded column by column.
struct TensorBond {
  double zx, zy, zz, fx, fy, fz, cxx, cyy, czz, cxy, cxz, cyz;
};
template <bool WithF0 = true>
CG_PD_LAW inline TensorBond load_tensor(const double* const* col, std::int64_t c) {
  if constexpr (WithF0)
    return {col[0][c], col[1][c], col[2][c], col[3][c], col[4][c],  col[5][c],
            col[6][c], col[7][c], col[8][c], col[9][c], col[10][c], col[11][c]};
  return {col[0][c], col[1][c], col[2][c], 0, 0, 0, col[6][c], col[7][c], col[8][c], col[9][c], col[10][c], col[11][c]};
}

struct TensorForce {
  double x, y, z;
};

// WithF0 false: C eta only (f0 is then summed per node once, outside the bond loop).
template <bool WithF0 = true>
CG_PD_LAW inline TensorForce tensor_force(const TensorBond& t, double ex, double ey, double ez) {
  const TensorForce c{t.cxx * ex + t.cxy * ey + t.cxz * ez, t.cxy * ex + t.cyy * ey + t.cyz * ez,
                      t.cxz * ex + t.cyz * ey + t.czz * ez};
  if constexpr (WithF0) return {t.fx + c.x, t.fy + c.y, t.fz + c.z};
  return c;
}

CG_PD_LAW inline double tensor_energy(const TensorBond& t, const TensorForce& g, double ex, double ey, double ez) {
  return 0.5 * ((t.fx + g.x) * ex + (t.fy + g.y) * ey + (t.fz + g.z) * ez);
}

}  // namespace cg::pd::kernels
