#pragma once
// LAMMPS PERI (peri/pmb or peri/lps) data and input for a 3D body: its nodes (atom_style peri:
// volume, density, velocity) and standard PD parameters at the horizon delta fitted to the
// elastic constants of the body's bonds (K, G: Voigt averages of c_ijkl, cg::rescale::pd_parameters).
// The exported model's own elastic tensor on the body's nodes (LAMMPS' discrete sums with its
// partial volumes beta, lc = the lattice spacing), linearized, node by node and averaged with
// weights V_i (exact for a periodic body under homogeneous strain):
//   PMB  c_ijkl = (c/V) sum_pairs r0 beta V_i V_j e_i e_j e_k e_l
//   LPS  c_ijkl = (1/V) sum_i V_i [K (3/m_i)^2 M_ij M_kl + (15 G/m_i) sum_j a_j (e e - M/m_i)_ij (e e - M/m_i)_kl]
//        a_j = w r0^2 V_j beta, m_i = sum_j a_j, M = sum_j a_j e e, w = 1/r0 (LAMMPS' influence)
// fit = "discrete": the coefficients whose model tensor has the body's Voigt K and G on these
//   nodes (PMB: K only, its G is then that of a central-force solid; LPS with isotropic second
//   moments M = m/3 I: K and G themselves);
// fit = "continuum": PMB c = 18 K/(pi delta^4), LPS K, G (the continuum formulas; the discrete
//   body's moduli differ by the quadrature error of the family sums, reported).
// peri/lps is refused for periodic bodies: LAMMPS' fix PERI_NEIGH (29 Sep 2021) sums the
// weighted volume m without the minimum image (bonds across the boundary count with the box
// length), which gave half the fitted bulk modulus on a periodic test crystal.
// The files are cg-pd's --export-lammps (cg::pd::export_lammps: body.data, in.pd with fix nve,
// damage, a final %.17g dump), with this fit's comment lines added.
#include <Eigen/Dense>

#include <cstdint>
#include <limits>
#include <string>

#include "cg/body/body.hpp"
#include "cg/export/output.hpp"

namespace cg::exporter {

struct PeriOptions {
  std::string model = "lps";                             // lps | pmb
  std::string fit = "discrete";                          // discrete | continuum
  double horizon = 0;                                    // delta [L]; 0: the body's horizon
  double lattice_spacing = 0;                            // lc [L]; 0: the body's spacing (Body::spacing)
  double s00 = std::numeric_limits<double>::infinity();  // critical stretch (infinite: no failure)
  double alpha = 0;
  double dt = 0;  // 0: half the stable time step estimate
  std::int64_t steps = 100;
  std::int64_t thermo_every = 0;  // 0: steps / 10
};

struct PeriFit {
  std::string style;  // peri/pmb | peri/lps
  std::string fit;
  double horizon = 0, lattice_spacing = 0;
  double K = 0, G = 0;          // the body's Voigt moduli [E/L^3]
  double c = 0;                 // peri/pmb micromodulus [E/L^7]
  double lps_K = 0, lps_G = 0;  // peri/lps coefficients [E/L^3]
  Eigen::Matrix<double, 9, 9> body_tensor = Eigen::Matrix<double, 9, 9>::Zero();
  Eigen::Matrix<double, 9, 9> model_tensor = Eigen::Matrix<double, 9, 9>::Zero();
  double model_K = 0, model_G = 0;  // Voigt moduli of model_tensor
  double stable_dt = 0;             // cg-pd's estimate for the exported model [T]
  std::size_t bonds = 0;            // LAMMPS' bonds (each pair once)
  std::string text() const;         // what was fitted and how well, one quantity per line
};

// Voigt bulk and shear moduli of c_ijkl (9x9): K = c_iijj/9, G = (c_ijij - c_iijj/3)/10.
double voigt_bulk(const Eigen::Matrix<double, 9, 9>& c);
double voigt_shear(const Eigen::Matrix<double, 9, 9>& c);

PeriFit fit_peri(const body::Body& b, const PeriOptions& opt = {});
// body.data and in.pd into `out` (committed by the caller).
void write_peri(const body::Body& b, const PeriOptions& opt, const PeriFit& fit, OutputSet& out,
                const std::string& header);

}  // namespace cg::exporter
