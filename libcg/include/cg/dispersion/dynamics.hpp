#pragma once
// Harmonic lattice dynamics of a crystal with several basis sites.
//   Force constants Phi_{a0,bR} = d^2E / du_{a0} du_{bR} [E/L^2] (site b in cell R seen from site
//   a of the reference cell), stored as terms (a, b, d, Phi) with d = tau_b + R - tau_a [L] the
//   bond vector. Equation of motion m_a u''_a = -sum_{bR} Phi_{a0,bR} u_{bR}.
//   Dynamical matrix (d x d blocks, d = dimension: only the first d displacement components)
//     D_ab(q) = ftm2v / sqrt(m_a m_b) sum_terms Phi e^{i q.d}              [1/T^2]
//   (ftm2v converts force/mass to acceleration in the run's units: omega is in 1/T.)
//   Hermiticity and the acoustic sum rule are imposed: the off-site part is replaced by
//   (D + D^H)/2 (Phi_{a0,bR} and Phi_{b0,a(-R)}^T averaged: the energy-consistent dynamics of any
//   bond set, unchanged where bonds already mirror), and the on-site blocks are set from
//   translation invariance, Phi_{a0,a0} = -sym(sum_{(b,R) != (a,0)} Phi_{a0,bR}), so that a
//   rigid translation costs no energy (omega = 0 at q = 0 for the acoustic branches).
//   omega = sqrt(eigenvalue); a negative eigenvalue (unstable mode) is reported as -sqrt(|.|).
//   Eigen::SelfAdjointEigenSolver; branches are connected from point to point of a path line by
//   the largest eigenvector overlaps |e_i(k_prev)^H e_j(k)|^2 (greedy assignment), and sorted
//   by frequency at the start of each line.
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cg/dispersion/lattice.hpp"
#include "cg/dispersion/path.hpp"

namespace cg::dispersion {

struct FcTerm {
  int a = 0, b = 0;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();    // [L]
  Eigen::Matrix3d phi = Eigen::Matrix3d::Zero();  // [E/L^2]
};

struct ForceConstants {
  Crystal crystal;
  std::vector<FcTerm> terms;                // off-site terms ((b,R) != (a,0)); on-site from the sum rule
  std::vector<Eigen::Matrix3d> onsite_raw;  // measured on-site blocks per basis site (empty if none)
  std::string description;                  // how they were obtained
  // max_a |Phi_raw_aa + sum_{off-site} Phi_ab| / |Phi_raw_aa| (Frobenius), 0 when not measured:
  // how far the measured constants were from translation invariance before it was imposed.
  double asr_violation() const;
};

// D(q) [1/T^2] (Hermitian, sum rule imposed), size (nbasis d) x (nbasis d).
Eigen::MatrixXcd dynamical_matrix(const ForceConstants& fc, const Eigen::Vector3d& q);

// One source's dispersion along a path (the data every output writes).
struct Curve {
  std::string name;    // source name (configuration table)
  std::string kind;    // lattice_dynamics | fluctuation | sed | body | closed_form | pd_lattice
  std::string method;  // finite_displacement | analytic | fix_phonon | modal | bloch | ... (free text)
  std::string units = "lj";
  std::size_t nbranch = 0;
  std::vector<KPoint> points;
  std::vector<double> omega;        // points x nbranch [1/T]
  std::vector<double> omega_error;  // same shape (statistical standard error) or empty
  std::vector<double> linewidth;    // same shape (Lorentzian FWHM [1/T]) or empty
  std::vector<std::string> notes;   // what was done, for the report and provenance
  Crystal crystal;                  // the cell the branches belong to (band.yaml)
  double w(std::size_t p, std::size_t b) const { return omega[p * nbranch + b]; }
};

// Frequencies (and connected branches) of the force constants along the points of a path.
Curve solve_bands(const ForceConstants& fc, const std::vector<KPoint>& points, bool connect = true);

// Eigenvalues omega (ascending, signed sqrt) and eigenvectors (columns) of a Hermitian D [1/T^2].
void eigen_modes(const Eigen::MatrixXcd& D, Eigen::VectorXd& omega, Eigen::MatrixXcd& vectors);

// Greedy maximum-overlap assignment: perm[i] = column of `next` continuing column i of `prev`.
std::vector<int> connect_modes(const Eigen::MatrixXcd& prev, const Eigen::MatrixXcd& next);

}  // namespace cg::dispersion
