#pragma once
// Test helper: run a small LAMMPS input through library.h (LAMMPS is the independent reference)
// and collect positions, types, forces, potential energy and the pressure tensor, in id order.
#include <lammps/library.h>

#include <Eigen/Dense>

#include <array>
#include <cstdio>
#include <string>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::testing {

struct LammpsRef {
  cg::Box box;
  std::vector<double> x, f;  // 3N, by id
  std::vector<std::int32_t> type;
  double pe = 0;
  std::array<double, 6> p{};  // pxx pyy pzz pxy pxz pyz (pressure units)
  std::size_t natoms() const { return type.size(); }
};

inline LammpsRef run_lammps(const std::vector<std::string>& commands) {
  const char* args[] = {"liblammps", "-screen", "none", "-log", "none", "-nocite"};
  void* lmp = lammps_open_no_mpi(6, const_cast<char**>(args), nullptr);
  for (const auto& c : commands) lammps_command(lmp, c.c_str());
  lammps_command(lmp, "thermo_style custom step pe press pxx pyy pzz pxy pxz pyz");
  lammps_command(lmp, "thermo_modify norm no");
  lammps_command(lmp, "run 0");
  LammpsRef r;
  const int n = static_cast<int>(lammps_get_natoms(lmp));
  r.x.resize(3 * n);
  r.f.resize(3 * n);
  r.type.resize(n);
  lammps_gather_atoms(lmp, const_cast<char*>("x"), 1, 3, r.x.data());
  lammps_gather_atoms(lmp, const_cast<char*>("f"), 1, 3, r.f.data());
  std::vector<int> t(n);
  lammps_gather_atoms(lmp, const_cast<char*>("type"), 0, 1, t.data());
  for (int i = 0; i < n; ++i) r.type[i] = t[i];
  r.pe = lammps_get_thermo(lmp, "pe");
  const char* keys[] = {"pxx", "pyy", "pzz", "pxy", "pxz", "pyz"};
  for (int k = 0; k < 6; ++k) r.p[k] = lammps_get_thermo(lmp, keys[k]);
  double lo[3], hi[3], xy, yz, xz;
  int pf[3], bf;
  lammps_extract_box(lmp, lo, hi, &xy, &yz, &xz, pf, &bf);
  r.box.lo = {lo[0], lo[1], lo[2]};
  r.box.len = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  r.box.xy = xy;
  r.box.xz = xz;
  r.box.yz = yz;
  r.box.periodic = {pf[0] != 0, pf[1] != 0, pf[2] != 0};
  lammps_close(lmp);
  return r;
}

// LAMMPS' potential energy of a crystal set up by `setup` (a prism box with lo = 0 and edges
// lx, ly, lz, tilts zero) after the homogeneous deformation F (atoms remapped affinely), then
// `pair`. Energies are rotation invariant, so F is replaced by R of F = QR (upper triangular,
// LAMMPS' box matrix): box edges R diag(lx, ly, lz).
inline double deformed_energy(std::vector<std::string> setup, const std::vector<std::string>& pair,
                              const Eigen::Matrix3d& F, double lx, double ly, double lz) {
  Eigen::HouseholderQR<Eigen::Matrix3d> qr(F);
  Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
  for (int i = 0; i < 3; ++i)
    if (R(i, i) < 0) R.row(i) *= -1;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "change_box all x final 0 %.17g y final 0 %.17g z final 0 %.17g xy final %.17g xz final %.17g yz final "
                "%.17g remap units box",
                R(0, 0) * lx, R(1, 1) * ly, R(2, 2) * lz, R(0, 1) * ly, R(0, 2) * lz, R(1, 2) * lz);
  setup.push_back(buf);
  setup.insert(setup.end(), pair.begin(), pair.end());
  return run_lammps(setup).pe;
}

// Second derivative of E at 0 by central differences with Richardson extrapolation (steps e,
// e/2): truncation O(e^4).
template <class Fn>
double second_derivative(Fn E, double e) {
  const double E0 = E(0.0);
  auto D = [&](double h) { return (E(h) - 2 * E0 + E(-h)) / (h * h); };
  return (4 * D(e / 2) - D(e)) / 3;
}

// A perturbed fcc crystal (seeded displacements) in a possibly triclinic periodic box.
inline std::vector<std::string> fcc_commands(const std::string& units, double a, int n, double tilt_xy, double tilt_xz,
                                             double tilt_yz, double jitter, int ntypes = 1) {
  std::vector<std::string> c = {"units " + units, "atom_style atomic", "boundary p p p",
                                "lattice fcc " + std::to_string(a)};
  const std::string N = std::to_string(n);
  if (tilt_xy != 0 || tilt_xz != 0 || tilt_yz != 0)
    c.push_back("region box prism 0 " + N + " 0 " + N + " 0 " + N + " " + std::to_string(tilt_xy) + " " +
                std::to_string(tilt_xz) + " " + std::to_string(tilt_yz) + " units lattice");
  else
    c.push_back("region box block 0 " + N + " 0 " + N + " 0 " + N + " units lattice");
  c.push_back("create_box " + std::to_string(ntypes) + " box");
  c.push_back("create_atoms 1 box");
  for (int t = 1; t <= ntypes; ++t) c.push_back("mass " + std::to_string(t) + " 1.0");
  if (ntypes > 1) c.push_back("set type 1 type/fraction 2 0.5 4321");
  if (jitter > 0)
    c.push_back("displace_atoms all random " + std::to_string(jitter) + " " + std::to_string(jitter) + " " +
                std::to_string(jitter) + " 12345 units box");
  return c;
}

}  // namespace cg::testing
