#pragma once
// The many-body state term of a linear-bond body in the engine (model linear_tensor; the math
// and its units in cg/body/state.hpp):
//   G_i = sum_j V_j eta_ij (x) M_i^-1 xi_ij,  M_i = sum_j V_j xi_ij (x) xi_ij  (intact bonds at setup)
//   W_i = sigma_s : G_i + 1/2 G_i : N : G_i,  P_i = sigma_s + N : G_i,  Q_i = P_i M_i^-1
//   bond i -> j: g = (Q_i + Q_j) xi_ij per V_i V_j on i (f_i += V_j g, f_j -= V_i g)
// eta_ij = d - xi_ij with d = y_j - y_i at the periodic image nearest to xi (as the tensor bonds).
// Two passes over the bonds (G, then forces), serial below kOmpMinNodes, else each pass over
// per-thread copies of its output summed once. Memory: 9 + 9 doubles and 1 byte per node (M^-1,
// G then Q, the family's symmetry), and during a pass 9 doubles per node per thread (the copies).
// Broken bonds leave G and the forces; M stays that of the reference family.
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "cg/pd/model.hpp"

namespace cg::pd {

class StateTerm {
 public:
  // The body's state term (body.state must be true).
  explicit StateTerm(const Body& body);
  // Reference vectors of stored bond q: xi(q) = column 0..2 of class cls[q] in `table` (nc classes,
  // laws/tensor.hpp). Computes M_i^-1 (the pseudo-inverse for a node whose bonds span fewer
  // than 3 directions: its gradient within their span).
  void setup(const Bonds& b, const ForceInput& in, const std::int32_t* cls, const double* table, std::size_t nc);
  // Adds the state forces (and energy densities and virial when out.energy is set).
  void add(const Bonds& b, const ForceInput& in, ForceOutput& out);
  // Its pair forces for the stress tensor (Model::pair_forces).
  void pair_forces(const Bonds& b, const ForceInput& in, PairForces& out) const;
  // Adds a bound of its stiffness per node, |N| (sum_j V_j |M_i^-1 xi_ij|)^2 (time step), at the
  // nodes it can act on: those whose family is not centrosymmetric (free surfaces, jittered
  // nodes) and their partners. Elsewhere the term has no stiffness (the header comment). After setup.
  void add_stiffness(const Bonds& b, const ForceInput& in, std::vector<double>& k) const;
  bool ready() const { return !minv_.empty(); }
  // True when every node's family is centrosymmetric (each bond xi to a node of volume V has a
  // bond -xi to a node of the same volume, to 1e-9 of the horizon and of V) and no bond is
  // broken: the term's forces then vanish identically (the header comment of cg/body/state.hpp),
  // and force-only passes may skip it; energy passes (energy, virial) evaluate it in full.
  bool balanced() const { return balanced_; }
  void bonds_broke() { balanced_ = false; }
  std::size_t bytes() const { return (minv_.size() + q_.size()) * sizeof(double) + asymmetric_.size(); }

 private:
  Eigen::Vector3d xi(std::size_t q) const;
  Eigen::Vector3d eta(const Bonds& b, const ForceInput& in, std::size_t i, std::size_t q,
                      const Eigen::Vector3d& z) const;
  // q_ = Q_i from the current positions (energy densities into w when non-null).
  void gradients(const Bonds& b, const ForceInput& in, double* w) const;

  Eigen::Matrix<double, 9, 9> N_;
  Eigen::Matrix3d sigma_;
  const std::int32_t* cls_ = nullptr;
  const double* table_ = nullptr;
  std::size_t nc_ = 0;
  // Per node, 1 when its family of intact bonds is not centrosymmetric (balanced() above).
  std::vector<std::uint8_t> asymmetric_nodes(const Bonds& b, const ForceInput& in) const;

  bool balanced_ = false;
  std::vector<std::uint8_t> asymmetric_;  // asymmetric_nodes() at setup
  std::vector<double> minv_;              // 9 per node, row-major
  mutable std::vector<double> q_;         // 9 per node, scratch of gradients(): G_i, then Q_i
};

}  // namespace cg::pd
