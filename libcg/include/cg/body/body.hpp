#pragma once
// The statistically defined peridynamic body (docs/theory.md §3) and its discretization.
//
// Input (AtomSet): per-atom Gaussian position statistics P_k = N(x_k, S_k), masses M_k [M],
// species, the periodic box and the potential (TOML). Output (Body):
//   nodes     x_I [L], volume V_I [L^d], mass m_I [M]     (rho = m/V [M/L^d])
//   family    the continuum strain energy density of node I as a sum over family bonds b:
//               W(x_I, Y) = 1/2 sum_b c_b Phi_b(s_b Y<xi_b>)                         [E/L^d]
//             c_b [1/L^d] weight, xi_b [L] reference bond, s_b (dimensionless) rescaling factor,
//             Phi_b(y) = E_Z[ phi_{t_i t_j}(|y + Z|) ], Z ~ N(0, S_b), S_b = S_i + S_j  [E]
//             (pair potentials; the relative position of atoms i, j is Gaussian with mean
//              x_j - x_i and covariance S_i + S_j; Phi = phi exactly when S_b = 0, i.e. T = 0).
//             The atomistic body has c_b = 1/V_I and one family bond per atom pair and direction
//             (rho(x) = sum_k M_k P_k lumped to the node at the mean position).
//   bonds     CSR over nodes (offsets[N+1], partner[nnz]): the node-pair view engines use, with
//             reference vector zeta [L] (x_J - x_I plus the periodic image), the linearization
//             per unit volume squared of the bond micropotential w(eta) [E/L^(2d)] at eta = 0:
//               w(eta) ~ w0 + f0 . eta + 1/2 eta^T C eta,  f0 [E/L^(2d+1)], C [E/L^(2d+2)]
//             so that U = 1/2 sum_I V_I sum_J V_J w_IJ. For the atomistic body the bond of a pair
//             carries its full nonlinear micropotential (family bond `family_of_bond`).
//   EAM       (multibody psi_k) W keeps the embedding energy for total energies (energy()), and
//             the bonds carry the linearization from the atomistic force constants:
//             f0 = central pair force decomposition, C = -sym(Phi_IJ)/(V_I V_J) with Phi_IJ the
//             3x3 block d^2E/dy_I dy_J (I != J, per periodic image), exact for the harmonic energy
//             of every displacement (acoustic sum rule), forces exact when Phi_IJ is symmetric
//             (centrosymmetric crystals). Bonds then reach 2 x cutoff.
#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cg/core/geometry.hpp"
#include "cg/potential/potential.hpp"

namespace cg::body {

// Per-atom statistics: the library input of cg-body (no file format attached).
struct AtomSet {
  std::string units = "lj";
  int dimension = 3;
  Box box;
  std::vector<double> mean;           // 3N [L]
  std::vector<double> covariance;     // 9N [L^2] row-major 3x3 per atom (zero: exact positions)
  std::vector<double> mass;           // N [M]
  std::vector<std::int32_t> species;  // N, LAMMPS types (1-based)
  std::string potential;              // TOML table of the potential (cg::potential)
  std::string source = "<atoms>";     // names the input in messages
  double temperature = 0;             // informational [temperature units]
  std::size_t natoms() const { return mass.size(); }
  // Throws cg::Error naming `source` for inconsistent sizes, bad masses, non-PSD covariances.
  void validate() const;
};

struct BodyOptions {
  double horizon = 0;         // [L]; 0: potential cutoff (+ thermal margin), 2 cutoff for EAM
  int quadrature = 5;         // Gauss-Hermite points per dimension for thermal averages
  double thermal_margin = 6;  // default horizon adds this many relative-position std devs
  bool state_term = true;     // EAM: add the many-body state term (cg/body/state.hpp)
};

// One term of a node's strain energy density (see the header comment).
struct FamilyBond {
  Eigen::Vector3d xi = Eigen::Vector3d::Zero();  // [L]
  std::int32_t ti = 1, tj = 1;                   // species of the two ends
  std::array<double, 6> cov{};                   // S_b xx yy zz xy xz yz [L^2]
  double weight = 0;                             // c_b [1/L^d]
  double scale = 1;                              // s_b
  std::int32_t partner = -1;                     // node of the partner (atomistic bodies), else -1
};

// The one peridynamic body data model of the toolchain: written by cg-body, cg-homogenize and
// cg-rescale (body.h5, docs/schemas/body.md), simulated by cg-pd (which also makes bodies from
// LAMMPS PERI data files and lattices: those have no bonds, the engine builds them from its
// model's horizon), analysed by cg-dispersion.
struct Body {
  std::string units = "lj";
  int dimension = 3;
  Box box;
  double horizon = 0;                // [L]
  std::string kind = "atomistic";    // atomistic | homogenized | rescaled
  std::string potential;             // TOML table
  std::vector<std::string> history;  // one line per stage that made or changed it
  bool embedded = false;             // EAM: W has embedding terms, bonds are linear
  double temperature = 0;
  double node_spacing = 0;                      // [L] of a grid body (0: atomistic)
  std::array<int, 3> grid_shape{0, 0, 0};       // nodes per dimension of a grid body (0: none)
  std::array<double, 3> grid_spacing{0, 0, 0};  // [L]

  // nodes
  std::vector<double> x;              // 3N [L]
  std::vector<double> volume;         // N [L^d]
  std::vector<double> mass;           // N [M]
  std::vector<std::int32_t> species;  // N (atomistic) or 0 (mixed)
  std::vector<double> embedding;      // EAM: per-node embedding energy F(rho_I) at reference [E]
  // optional node data (empty: the default)
  std::vector<std::int64_t> id;       // N unique node ids (default 1..N)
  std::vector<double> velocity;       // 3N initial velocities [L/T] (default at rest)
  std::vector<std::uint8_t> no_fail;  // N, 1: the node's bonds never break (default 0)
  double lattice_spacing = 0;         // lc [L] of the engine's contact and partial-volume rules
                                      // (0: spacing())
  std::string source = "<body>";      // names the body in messages (file or generator)

  // The many-body (state) term of a linear-bond body (cg/body/state.hpp): one per body (a
  // uniform crystal), absent (false) for pair bodies, whose bonds carry their whole energy.
  bool state = false;
  Eigen::Matrix<double, 9, 9> state_modulus = Eigen::Matrix<double, 9, 9>::Zero();  // N (ij, kl) [E/L^d]
  Eigen::Matrix3d state_stress = Eigen::Matrix3d::Zero();                           // sigma_s [E/L^d]

  // family (continuum energy density), CSR over nodes
  std::vector<std::int64_t> family_offsets;  // N+1
  std::vector<FamilyBond> family;

  // node-pair bonds, CSR over nodes
  std::vector<std::int64_t> offsets;         // N+1
  std::vector<std::int32_t> partner;         // nnz
  std::vector<double> zeta;                  // 3 nnz [L]
  std::vector<double> f0;                    // 3 nnz [E/L^(2d+1)]
  std::vector<double> C;                     // 9 nnz [E/L^(2d+2)] row-major, symmetric
  std::vector<std::int64_t> family_of_bond;  // nnz: the family bond it carries in full, or -1

  std::size_t nodes() const { return volume.size(); }
  std::size_t nbonds() const { return partner.size(); }
  bool has_bonds() const { return !offsets.empty(); }
  double total_mass() const;
  double total_volume() const;
  double density(std::size_t i) const { return mass[i] / volume[i]; }  // [M/L^d]
  std::int64_t node_id(std::size_t i) const { return id.empty() ? static_cast<std::int64_t>(i) + 1 : id[i]; }
  std::int32_t type(std::size_t i) const { return species.empty() ? 1 : species[i]; }
  // Node spacing [L]: lattice_spacing, else the grid's node_spacing, else (mean volume)^(1/d).
  double spacing() const;
};

// Checks sizes and values: finite positions and velocities, positive finite volumes and
// masses, unique ids, CSR offsets monotone with partners in range, finite bond and family data,
// dimension 1..3. Throws cg::Error naming `where`, the node (id) or the bond and the value.
void validate(const Body& b, const std::string& where);

// Reorders the nodes: new node k is old node perm[k] (every per-node array, both CSR structures
// with their partner indices, the family bonds' partners). perm must be a permutation of 0..N-1.
void permute_nodes(Body& b, const std::vector<std::size_t>& perm);

// cg-body: build the atomistic statistical body. Throws cg::UsageError for a horizon that
// is too small to hold any bond or smaller than the nearest-neighbour distance.
Body build_body(const AtomSet& atoms, const BodyOptions& opt = {});

// Evaluates family micropotentials: Phi_b and its gradient/Hessian at a deformed vector y,
// with the Gauss-Hermite rule for S_b != 0 (exact for S_b = 0).
class BondEvaluator {
 public:
  BondEvaluator(const std::string& potential_toml, int quadrature = 5);
  ~BondEvaluator();
  BondEvaluator(const BondEvaluator&) = delete;
  BondEvaluator& operator=(const BondEvaluator&) = delete;
  // Phi_b(s_b y) [E], its gradient with respect to y [E/L], and Hessian [E/L^2].
  double energy(const FamilyBond& b, const Eigen::Vector3d& y, Eigen::Vector3d* grad = nullptr,
                Eigen::Matrix3d* hess = nullptr) const;
  // The quadrature's directions of a bond: sqrt(lambda_k) times the eigenvectors of S_b with
  // lambda_k > 0 (none when S_b = 0). Computed once, they make repeated evaluations cheaper.
  struct Axes {
    std::array<Eigen::Vector3d, 3> v;
    int n = 0;
  };
  static Axes axes(const FamilyBond& b);
  double energy(const FamilyBond& b, const Axes& ax, const Eigen::Vector3d& y, Eigen::Vector3d* grad = nullptr,
                Eigen::Matrix3d* hess = nullptr) const;
  const potential::Potential& potential() const { return *pot_; }

 private:
  std::unique_ptr<potential::Potential> pot_;
  std::vector<Eigen::Vector3d> nodes_;
  std::vector<double> weights_;
};

// Total strain energy of the body under the homogeneous deformation y = F x [E]
// (U = sum_I V_I W(x_I, F), Y<xi> = F xi), nonlinear, from the family. EAM bodies include
// the embedding energies, evaluated by the atomistic formula.
double homogeneous_energy(const Body& b, const Eigen::Matrix3d& F, int quadrature = 5);
// Linearized total energy for y = x + H x, from the node-pair bonds and the state term:
//   U_lin = 1/2 sum_I V_I sum_J V_J [f0 . H zeta + 1/2 (H zeta)^T C (H zeta)]
//           + sum_I V_I [sigma_s : H + 1/2 H : N : H]                                [E]
// (the state term's nonlocal gradient is H exactly for a homogeneous deformation).
double linear_homogeneous_energy(const Body& b, const Eigen::Matrix3d& H);
// Elastic tensor c_ijkl = d^2 (U_lin/V) / dH_ij dH_kl [E/L^d], as 9x9 (ij, kl): the bonds'
// (bond_elastic_tensor, cg/body/state.hpp) plus the state modulus N.
Eigen::Matrix<double, 9, 9> elastic_tensor(const Body& b);

// Atomistic bodies: PD strain energy and internal forces for deformed node positions y (3N):
// deformed bond = y_J - y_I + Fbox (zeta - (x_J - x_I)) (periodic image follows the box map
// Fbox). Forces are V_I * (internal force density) = -dU/dy_I [E/L].
struct NodalEvaluation {
  double energy = 0;
  std::vector<double> force;  // 3N
};
NodalEvaluation nodal_energy_forces(const Body& b, const std::vector<double>& y,
                                    const Eigen::Matrix3d& Fbox = Eigen::Matrix3d::Identity(), int quadrature = 5);

// Symmetric 3x3 <-> 6 (xx yy zz xy xz yz).
Eigen::Matrix3d sym_from6(const std::array<double, 6>& s);
std::array<double, 6> sym_to6(const Eigen::Matrix3d& m);

// Recompute the linearized node-pair bond data of every bond that carries a family bond in
// full (family_of_bond >= 0): f0 = c/V_J grad Phi, C = c/V_J Hess Phi.
void linearize_carried_bonds(Body& b, int quadrature = 5);

}  // namespace cg::body

namespace cg::body {

// A regular node grid over an orthogonal box: node (i,j,k) at lo + (i+1/2, j+1/2, k+1/2) h,
// n[d] = 1 along unused dimensions (d >= dimension). Node index i + n0 (j + n1 k).
struct Grid {
  std::array<int, 3> n{1, 1, 1};
  std::array<double, 3> h{1, 1, 1};  // spacing [L]
  std::array<double, 3> lo{0, 0, 0};
  std::array<bool, 3> periodic{true, true, true};
  int dimension = 3;
  std::size_t size() const { return static_cast<std::size_t>(n[0]) * n[1] * n[2]; }
  Eigen::Vector3d position(std::size_t I) const;
  std::array<int, 3> index(std::size_t I) const;
  // Node at integer offset m from node I (periodic wrap), or -1 outside a non-periodic grid.
  long offset(std::size_t I, const std::array<int, 3>& m) const;
  double cell_measure() const;  // h0 (1D), h0 h1 (2D), h0 h1 h2 (3D)
};

// The grid of a grid body (cg-homogenize, cg-rescale): grid_shape, grid_spacing, the box's lo
// and periodic flags. Throws cg::Error for an atomistic body.
Grid grid_of(const Body& b);

// One grid vector of the split below: offset m (in nodes), weight N(m), partner node.
struct GridSplit {
  std::array<int, 3> m{0, 0, 0};
  double weight = 0;
  std::size_t node = 0;
};
// The split of a bond vector xi of node I onto the grid vectors zeta = m h used by
// grid_bonds_from_family (weights keeping sum N = 1, sum N zeta = xi, sum N zeta zeta^T =
// xi xi^T, per used dimension); m = 0 is left out (zero length), as are partners outside a
// non-periodic grid. Throws cg::Error when xi has a component along an unused dimension.
std::vector<GridSplit> split_on_grid(const Grid& g, std::size_t I, const Eigen::Vector3d& xi);

// Rebuild the node-pair bonds of a grid body from its family (the re-discretization
// quadrature): each family bond xi (geometric vector) is split onto the grid vectors
// zeta = (n + m) h, m in {-1,0,1} per used dimension, with 1D quadratic Lagrange weights
// N_m(t), t = xi/h - n, so that sum N = 1, sum N zeta = xi and sum N zeta zeta^T = xi xi^T
// (0th to 2nd moments): the linearized energy of every homogeneous deformation is kept
// exactly. f0_IJ = c N g / V_J, C_IJ = c N K / V_J (g, K: gradient and Hessian of Phi at xi).
// Sub-bonds with zeta = 0 carry no energy and are dropped; an on-grid xi gives one bond.
// Non-periodic dimensions: the stencil is shifted to stay inside the grid (the weights then
// extrapolate, still keeping the three moments), so bonds pointing out of the body are kept.
// Sub-bond weights can be negative when xi is off-grid (documented in cg-homogenize.md).
void grid_bonds_from_family(Body& b, const Grid& g, int quadrature = 5);

// The same split for explicit linear terms of node I: bond density at vector xi with weighted
// gradient g = c grad Phi [E/L^(d+1)] and Hessian K = c Hess Phi [E/L^(d+2)] (used for EAM
// bodies, whose linear bonds are not derived from a pair family).
struct LinearTerm {
  Eigen::Vector3d xi = Eigen::Vector3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();
};
void grid_bonds_from_terms(Body& b, const Grid& g,
                           const std::function<void(std::size_t, std::vector<LinearTerm>&)>& terms);

}  // namespace cg::body
