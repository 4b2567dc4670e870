#pragma once
// Hardy localization kernels psi(x) >= 0 with  ∫ psi dV = 1  [1/L^3], and the bond function
//   B(x; a, b) = ∫_0^1 psi(x - x_b - λ x_ab) dλ   [1/L^3],  x_ab = x_a - x_b,
// exact for step and cell (length of the λ interval inside the support / V), Gauss–Legendre on
// the λ interval clipped to the support otherwise (always 3 points for the quartic kernels, whose
// integrand is a degree-4 polynomial in λ: exact).
// psi(x) = f(r/R)/V, s = r/R (docs/theory.md §2.2):
//   step             1                   r = |x|          V = 4/3 π R^3
//   cubic_sphere     5 (1-3s²+2s³)       r = |x|          V = 4/3 π R^3
//   quartic_sphere   35/8 (1-s²)²        r = |x|          V = 4/3 π R^3
//   cubic_cylinder   10/3 (1-3s²+2s³)    r = √(x²+y²)     V = π R² Lz,   |z| < Lz/2
//   quartic_cylinder 3 (1-s²)²           r = √(x²+y²)     V = π R² Lz,   |z| < Lz/2
//   cubic_bar        2 (1-3s²+2s³)       r = |x|          V = 2 R Ly Lz, |y| < Ly/2, |z| < Lz/2
//   quartic_bar      15/8 (1-s²)²        r = |x|          V = 2 R Ly Lz
//   cell             1 on [-hx,hx)×[-hy,hy)×[-hz,hz)      V = 8 hx hy hz
//   gaussian         exp(-r²/2σ²)/Z on r < R (truncated, renormalized), Z = ∫_{r<R} exp(-r²/2σ²) dV
#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/core/registry.hpp"

namespace cg::density {

enum class KernelType {
  step,
  cubic_sphere,
  quartic_sphere,
  cubic_cylinder,
  quartic_cylinder,
  cubic_bar,
  quartic_bar,
  cell,
  gaussian
};

// The kernels by name (cg/core/registry.hpp; --list-kernels), in KernelType order: each entry
// makes its KernelType. A new kernel is an entry here plus its profile in Kernel's evaluations
// (value, bond function, support: switches on the type, kept so the stamping loops stay inlined).
const Registry<KernelType>& registered_kernels();
std::string list_kernels_text();

class Kernel {
 public:
  // radius R [L]; lengths: cylinder {Lz}, bar {Ly, Lz}, cell {hx, hy, hz}; sigma for gaussian.
  Kernel(KernelType t, double radius, std::array<double, 3> lengths = {0, 0, 0}, double sigma = 0, int quadrature = 8);
  // From [kernel] keys (prefix "kernel."): type, radius, length / lengths / half_widths, sigma,
  // quadrature. `box_len` gives defaults (cylinder Lz = lz, bar Ly = ly, Lz = lz, cell = box/2);
  // default_radius > 0 is the radius when the key is absent (else it is required).
  static Kernel from_config(const Config& cfg, const std::string& prefix, const std::array<double, 3>& box_len,
                            double default_radius = 0);
  // The radius cg-density takes when none is given: 1.5 (V/N)^(1/d), the atoms' mean spacing
  // times 1.5 (a few neighbours inside the kernel), capped below half the narrowest periodic
  // width of the box h [L] so that the kernel fits.
  static double default_radius(const Eigen::Matrix3d& h, const std::array<bool, 3>& periodic, std::size_t atoms,
                               int dimension);

  KernelType type() const { return type_; }
  std::string name() const;
  double radius() const { return R_; }
  double volume() const { return V_; }
  // psi(x) [1/L^3]
  double operator()(const Eigen::Vector3d& x) const;
  // Half extents of an axis-aligned box containing the support [L].
  Eigen::Vector3d half_extent() const;
  // λ ∈ [l0, l1] ⊂ [0, 1] where y - λ d lies in the support; false when empty.
  bool lambda_interval(const Eigen::Vector3d& y, const Eigen::Vector3d& d, double& l0, double& l1) const;
  // B = ∫_0^1 psi(y - λ d) dλ with y = x - x_b, d = x_a - x_b [1/L^3].
  double bond(const Eigen::Vector3d& y, const Eigen::Vector3d& d) const;
  bool exact_bond() const { return type_ == KernelType::step || type_ == KernelType::cell; }
  // Throws UsageError when the kernel overlaps its own periodic image: radius (cell: half
  // width) above half the box's perpendicular width in a periodic direction, or a cylinder /
  // bar length above the box length. `where` names the key in the message.
  void check_fits(const Eigen::Matrix3d& h, const std::array<bool, 3>& periodic, const std::string& where) const;
  // Profile f(s) for radial kernels (s = r/R in [0,1]) divided by V: psi = profile(s).
  double profile(double s) const;
  // Description for provenance / output attributes.
  std::string describe() const;
  const std::array<double, 3>& lengths() const { return L_; }
  double sigma() const { return sigma_; }
  int quadrature() const { return static_cast<int>(gl_x_.size()); }

 private:
  KernelType type_;
  double R_, V_ = 1, sigma_ = 0;
  std::array<double, 3> L_;
  std::vector<double> gl_x_, gl_w_;  // Gauss–Legendre on [0,1]
};

KernelType kernel_type(const std::string& name);  // throws UsageError listing the names
std::string kernel_name(KernelType t);

}  // namespace cg::density
