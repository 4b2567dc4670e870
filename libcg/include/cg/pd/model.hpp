#pragma once
// Peridynamic material models behind one generic bond loop.
// Force density on node i (force/length^3, the quantity LAMMPS PERI stores in f):
//   f_i = sum_j (T[x_i]<xi_ij> - T[x_j]<xi_ji>) V_j beta_ij,   node force F_i = V_i f_i,
//   acceleration a_i = f_i / rho_i. Potential energy E = sum_i V_i W_i (energy).
// Bond-based models: T = 1/2 f(s) e (e = unit deformed bond), so f_i = -sum_j f(s_ij) V_j beta (x_i-x_j)/r;
//   stretch s = (r - r0)/r0, micropotential w = r0 int_0^s f ds', W_i = 1/2 sum_j w V_j beta.
//   PMB: f = c s (c force/length^6, c = 18K/(pi delta^4)); table: f(s) tabulated per bond family;
//   linear: f_i = -sum_j c (xi_hat . (u_i - u_j))/r0 xi_hat V_j beta  (linearized PMB, xi_hat reference).
//     u_i - u_j = (y_i - y_j + n L) - (x0_i - x0_j + n L0), n the bond's reference image, L the
//     current box (L0 at setup): harmonic for any displacement, affine under stretch_box.
//   pmb_bond: f = c_ij s with c_ij = xi.C xi/|xi| from the body's micromodulus tensor (the central
//     projection of a body's bonds: drops their transverse stiffness and reference force).
// Tensor bonds of a body (linear_tensor, the body's own linearized bonds, body.h5 /bonds):
//   f_i = sum_j V_j (f0_ij + C_ij eta_ij), eta_ij = (y_j - y_i) - xi_ij, no partial volumes (the
//   body's volumes and quadrature weights are in C), W_i = 1/2 sum_j V_j (f0.eta + 1/2 eta.C.eta).
//   A bond stored once carries the symmetrized data of its two entries, f0 = (f0_ij - f0_ji)/2,
//   C = (C_ij + C_ji)/2: the exact gradient of U = 1/2 sum_i V_i sum_j V_j w_ij.
// Family bonds of a pair body (statistical: the nonlinear, thermally averaged W = sum P psi):
//   W_i = 1/2 sum_b c_b Phi_b(s_b Y_b), Phi_b(y) = E_Z[phi(|y + Z|)], Z ~ N(0, S_b) (Gauss-Hermite
//   as cg-body; exact when S_b = 0), Y_b the deformed family bond: atomistic bodies y_j - y_i of
//   the bond carrying it; grid bodies sum_m N_m (y_jm - y_i) with the weights of the bonds'
//   re-discretization (Y = F xi for every homogeneous F, so the energy of every homogeneous
//   deformation is the family's exactly). No failure; contact from the contact list.
// LPS (LAMMPS peri/lps): m_i = sum_j w |xi|^2 V_j beta, theta_i = (3/m_i) sum_j w |xi| e V_j beta,
//   t_ij = ((3K - 5G) theta_i / m_i) w |xi| + (15 G / m_i) w e,  e = r - r0, w = 1 or 1/|xi|;
//   W_i = K theta_i^2 / 2 + (15 G / (2 m_i)) sum_j w (e - theta_i |xi|/3)^2 V_j beta.
// Failure (as LAMMPS): a bond breaks when s > min(s0_i, s0_j) of the previous step, and
//   s0_i <- s00 - alpha * min_j s_ij over unbroken bonds (alpha = 0: constant critical stretch).
// Adding a model: one class below (or a bond functor in models.cpp), one registry entry, one test.
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/core/registry.hpp"
#include "cg/pd/bonds.hpp"
#include "cg/pd/contact.hpp"
#include "cg/pd/stress.hpp"

namespace cg::pd {

struct Failure {
  double s00 = std::numeric_limits<double>::infinity();
  double alpha = 0;
};

// Everything a force evaluation reads and writes. Arrays are node-indexed (3N interleaved).
struct ForceInput {
  std::size_t n = 0;
  const double* x = nullptr;    // current positions (unwrapped)
  const double* x0 = nullptr;   // reference positions
  const double* vol = nullptr;  // volumes
  bool uniform_volume = false;  // all volumes equal (the loops then skip gathering V_j)
  const std::uint8_t* no_fail = nullptr;
  Periodicity per;
  double half_lc = 0;                                        // half the lattice spacing (partial volumes)
  const double* s0 = nullptr;                                // critical stretch per node (previous step)
  double s0_min = -std::numeric_limits<double>::infinity();  // min of s0 (fast path; -inf: unknown)
  // Short-range contact of the bonded pairs (cg/pd/contact.hpp), added by models whose
  // bond_loop_contact() is true; null: none.
  const ContactParams* contact = nullptr;
  bool allow_break = true;  // false: evaluate only (energies for thermo output), break no bond
};

struct ForceOutput {
  double* f = nullptr;                    // force density, accumulated (3N)
  double* s0_new = nullptr;               // per node
  double* energy = nullptr;               // per-node energy density W_i, or null when not wanted
  double virial[6] = {0, 0, 0, 0, 0, 0};  // sum over bonds of F ⊗ r (xx yy zz xy xz yz), energy
  std::size_t contacts = 0;               // bonded pairs in contact (in.contact), accumulated
  std::size_t broken = 0;                 // bonds broken by this evaluation, accumulated
  // Optional, for the integrator: a model may, in the same pass as its last write of f, set
  // accel[3j+d] = f[3j+d] * accel_scale[j] (scale = ftm2v / rho) and the minimum of s0_new; it
  // then sets accel_done / s0_new_min_done. Models that do not leave them false.
  double* accel = nullptr;
  const double* accel_scale = nullptr;
  bool accel_done = false;
  double s0_new_min = std::numeric_limits<double>::infinity();
  bool s0_new_min_done = false;
};

struct LammpsPeri {
  std::string style;           // peri/pmb or peri/lps
  std::vector<double> coeffs;  // pair_coeff * * ... (s00 infinite: no failure)
};

class Model {
 public:
  virtual ~Model() = default;
  virtual std::string name() const = 0;
  virtual double horizon() const = 0;
  // Equivalent PMB micromodulus for the short-range contact force and the stable step.
  virtual double contact_micromodulus() const = 0;
  virtual const Failure& failure() const = 0;
  // One-time setup after the bonds are built (LPS weighted volumes, per-bond data taken from the
  // body through bonds.origin). Throws cg::Error when the body lacks what the model needs.
  virtual void setup(const Bonds& bonds, const ForceInput& in, const Body& body) {
    (void)bonds;
    (void)in;
    (void)body;
  }
  // Bytes of per-bond data the model holds (beyond Bonds::bytes()).
  virtual std::size_t bytes() const { return 0; }
  // LAMMPS' equivalent pair style and coefficients (peri/pmb: c horizon s00 alpha; peri/lps:
  // K G horizon s00 alpha), or none.
  virtual std::optional<LammpsPeri> lammps_peri() const { return std::nullopt; }
  // Adds bond forces to out.f (and energy densities to out.energy when non-null); sets s0_new;
  // breaks bonds (sign bits of bonds.r0, see bonds.hpp).
  virtual void compute(Bonds& bonds, const ForceInput& in, ForceOutput& out) = 0;
  // True when the model takes a periodic bond's current vector as the image nearest to its
  // reference vector (any bond length); false: the minimum image (bonds below half the box).
  virtual bool image_aware() const { return false; }
  // True when compute() adds the contact forces of the bonded pairs for in.contact (the
  // ContactList then holds only the other pairs); false: the ContactList holds all pairs.
  virtual bool bond_loop_contact() const { return false; }
  // k_i = sum_j C_ij V_j beta (C = c/|xi|: the stiffness of node i per unit volume), all nodes, for dt.
  virtual void node_stiffness(const Bonds& bonds, const ForceInput& in, std::vector<double>& k) const;
  // The bond forces at in.x as pairwise forces (cg/pd/stress.hpp: g_IJ on I per unit V_I V_J,
  // reference vector xi_IJ), for the stress tensor: sum over the pairs of V_J g (node I) and
  // -V_I g (node J) is the force density compute() gives without contact. Broken bonds are left
  // out. `reference` is the periodicity of the reference configuration (the body's box).
  virtual void pair_forces(const Bonds& bonds, const ForceInput& in, const Periodicity& reference,
                           PairForces& out) const = 0;
  // Parameters as "key=value" text for provenance and LAMMPS export.
  virtual std::string describe() const = 0;
};

// The PD models (cg/core/registry.hpp): each builds its model from the [model] table (keys under
// `table`) for a body. Adding a model is adding an entry in models.cpp (and its keys in keys.cpp).
using ModelFactory = std::function<std::unique_ptr<Model>(const Config&, const std::string& table, const Body&)>;
const Registry<ModelFactory>& model_registry();
std::unique_ptr<Model> make_model(const Config& cfg, const std::string& table, const Body& body);

// Direct constructors (tests, benchmarks).
std::unique_ptr<Model> make_pmb(double c, double delta, Failure fail);
std::unique_ptr<Model> make_linear_pmb(double c, double delta);
std::unique_ptr<Model> make_lps(double K, double G, double delta, Failure fail, bool inverse_influence = true);
// Tabulated bond force: stretch samples (ascending) and f(s) per family; bonds.family selects one
// (family 0 when absent). Linear interpolation inside, linear extrapolation outside.
std::unique_ptr<Model> make_table(std::vector<std::vector<double>> stretch, std::vector<std::vector<double>> force,
                                  double delta, Failure fail);
// PMB with per-bond micromodulus c = xi.C xi/|xi| from the body's bonds.
std::unique_ptr<Model> make_pmb_per_bond(double delta, Failure fail, const Body& body);
// The body's linearized tensor bonds (f0, C per bond, classes of equal bonds shared).
std::unique_ptr<Model> make_linear_tensor(Failure fail, const Body& body);
// The body's nonlinear family bonds, Gauss-Hermite rule of `quadrature` points per direction.
std::unique_ptr<Model> make_statistical(const Body& body, int quadrature = 5);

// The bond loops' instruction sets this CPU runs ("generic", "avx2", "avx512"; the best last).
// use_kernel_isa selects one for the whole process (tests, benchmarks; default: the best, or
// the environment's CG_PD_ISA = generic | avx2); kernel_isa() names the one in use.
std::vector<std::string> kernel_isas();
void use_kernel_isa(const std::string& name);
std::string kernel_isa();

// 3D critical stretch from a fracture energy G0 (energy/length^2): s0 = sqrt(5 G0 / (9 K delta)).
double critical_stretch_from_fracture_energy(double G0, double K, double delta);

}  // namespace cg::pd
