#pragma once
// Homogenization of a PD body (docs/theory.md §4):
//   rho_bar(x) = int_A phi(q) rho(x + q) dV_q          [M/L^d]
//   W_bar(x, Y) = int_A phi(q) W(x + q, Y) dV_q         [E/L^d]   (Y held fixed while q moves)
// evaluated at the nodes x_I of a regular grid of spacing h (may exceed the lattice constant).
// The input body's nodes k (atoms) are point masses m_k with energy V_k W_k; the quadrature of
// phi over the grid is normalized per input node,
//   a_kI = V_I phi(x_I - x_k) / sum_J V_J phi(x_J - x_k)       (direct sums), or
//   a_kI = sum_J w_kJ phi_{I-J} / sum_M phi_M                    (FFT: cloud-in-cell deposit w_kJ,
//                                                                 periodic convolution with FFTW)
// so that sum_I a_kI = 1: m_I = sum_k a_kI m_k, and node I's family weight of bond class b is
// c_bI = sum_k a_kI c_b V_k / V_I. Hence total mass and the total strain energy of EVERY
// homogeneous deformation, U(F) = sum_I V_I W_bar(x_I, F), equal the input body's exactly.
// (Both quadratures coincide when the input nodes sit on grid points.)
// Node-pair bonds are then rebuilt from the family (body::grid_bonds_from_family).
// EAM bodies (linearized bonds only): the atomistic node-pair bonds are spread the same way
// (direct sums), keeping mass and the linearized energy of every homogeneous deformation.
// Requires an orthogonal box; periodic directions must hold an integer number of nodes.
#include <array>
#include <string>
#include <vector>

#include "cg/body/body.hpp"
#include "cg/homogenize/weighting.hpp"

namespace cg::homogenize {

struct HomogenizeOptions {
  std::array<double, 3> spacing{0, 0, 0};  // node spacing per dimension [L] (required for d < dim)
  std::string method = "auto";             // auto (fft when periodic and classes fit) | fft | direct
  int quadrature = 5;                      // Gauss-Hermite points for thermal bonds
  std::size_t max_fft_fields = 2048;       // auto: at most this many bond-class grid fields
};

struct HomogenizeReport {
  std::string method;       // fft or direct
  std::size_t classes = 0;  // distinct family bond classes
  body::Grid grid;
};

// The node spacing cg-homogenize takes when none is given: per used dimension d, the box
// length divided into the whole number of cells nearest to L_d / (n V/N)^(1/dim), n = 4 atoms
// per node in 3D (one node per cubic cell of an fcc crystal), 2 in 1D and 2D [L].
std::array<double, 3> default_spacing(const body::Body& in);

body::Body homogenize_body(const body::Body& in, const Weighting& phi, const HomogenizeOptions& opt,
                           HomogenizeReport* report = nullptr);

// Periodic convolution of a real grid field with a kernel on the same grid (kernel index 0 is
// offset zero, wrapped), via FFTW r2c/c2r: out_I = sum_J kernel_{I-J} f_J.
void convolve_periodic(std::vector<double>& f, const std::array<int, 3>& n, const std::vector<double>& kernel);
// phi sampled at the periodic grid offsets (minimum image), normalized to sum 1.
std::vector<double> kernel_on_grid(const Weighting& phi, const body::Grid& g);

}  // namespace cg::homogenize
