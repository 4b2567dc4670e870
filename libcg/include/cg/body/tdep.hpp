#pragma once
// Temperature-dependent effective force constants (TDEP, Hellman et al. 2011) of a monatomic
// Bravais crystal from an MD trajectory, and the peridynamic body they define (docs/theory.md §9).
//
// Samples: frames t = 1..F of the trajectory, atom positions x_i(t) unwrapped with the
// centre-of-mass drift removed, mean positions mu_i = <x_i>, displacements
// u_i(t) = x_i(t) - mu_i [L] and forces f_i(t) [E/L] (stored by cg-md `run.forces = true` or
// `cg-md import` of a dump with fx fy fz; otherwise evaluated from the recorded potential).
//
// Model: the harmonic force field with pair blocks Phi(R) = d^2E/du_i du_j [E/L^2] for every
// lattice vector R = mu_j - mu_i with 0 < |R| <= cutoff, acoustic sum rule built in:
//     f_i = - sum_R Phi(R) (u_{i+R} - u_i)
// Symmetry imposed: Phi(-R) = Phi(R)^T and Phi(g R) = g Phi(R) g^T for every point operation g
// of the lattice (the cubic point group operations m3m that map the lattice vectors within the
// cutoff onto themselves). One orbit of lattice vectors under the group has one 3x3 block with
// the free parameters of its stabilizer (e.g. fcc nearest neighbours: 3). The parameters theta
// minimize  sum_t sum_i |f_i(t) + sum_R Phi(R; theta) (u_{i+R}(t) - u_i(t))|^2
// (linear least squares; normal equations solved by Eigen's complete orthogonal decomposition).
// In the canonical ensemble <f_i u_j^T> = -k_B T delta_ij I, so the unrestricted fit is
// Phi = k_B T <u u^T>^-1 (the fluctuation estimator of cg-dispersion); the restricted one is its
// projection on the symmetric short-range model.
//
// Body: the EAM path of build_body (linear force-constant bonds): node-pair bond I -> J with
// C = -Phi(R)/(V_I V_J) [E/L^(2d+2)], f0 = 0 (the fitted field has no first-order term in a
// Bravais lattice), no nonlinear pair family (embedded = true: bonds are linear only), so
// cg-homogenize, cg-dispersion and cg-pd take it like an EAM body.
#include <Eigen/Dense>
#include <filesystem>
#include <string>
#include <vector>

#include "cg/body/body.hpp"
#include "cg/potential/potential.hpp"

namespace cg::body {

struct ForceSamples {
  AtomSet atoms;  // mean positions, masses, species, box, potential; covariance = <u u^T>
  std::size_t frames = 0;
  std::vector<double> u;                // frames x 3N displacements from the mean [L]
  std::vector<double> f;                // frames x 3N forces [E/L]
  bool forces_from_trajectory = false;  // false: evaluated from the potential
  bool has_potential = false;           // the trajectory records a potential
  // Mean stress of the frames, sigma = -P [E/L^3]: from the recorded pressure tensor (LAMMPS'
  // thermo, kinetic part included), else the potential's virial plus the kinetic part
  // (sum m v v^T / V from the velocities, or N k_B T / V), else zero.
  Eigen::Matrix3d stress = Eigen::Matrix3d::Zero();
  std::string stress_source = "none";  // "thermo", "potential" or "none"
};

// The mean stress of frames [first, end) (ForceSamples::stress and stress_source); `pot` may be
// null (no recorded potential). Frames with a non-finite pressure tensor are skipped.
Eigen::Matrix3d trajectory_stress(const std::filesystem::path& traj, long first, const potential::Potential* pot,
                                  std::string* source);

// Frames [first, end) of an H5MD trajectory (first < 0 counts from the end). Throws cg::Error
// for fewer than 2 frames, non-finite positions or forces, and cg::UsageError when the file has
// no forces and no potential to evaluate them with.
ForceSamples read_force_samples(const std::filesystem::path& traj, long first = 0);

struct TdepOptions {
  double cutoff = 0;       // [L] range of the force constants; 0: potential cutoff + 6 relative
                           // position std devs (2 cutoff for EAM), capped below half the box width
  double tolerance = 0.1;  // lattice-vector matching, fraction of the nearest-neighbour distance
};

struct ForceConstantOrbit {
  Eigen::Vector3d R = Eigen::Vector3d::Zero();    // representative lattice vector [L]
  Eigen::Matrix3d Phi = Eigen::Matrix3d::Zero();  // its block d^2E/du_i du_j [E/L^2]
  int size = 0;                                   // lattice vectors in the orbit (R and -R both counted)
  int parameters = 0;                             // free parameters of the block
};

struct TdepFit {
  double cutoff = 0;
  int symmetry_operations = 0;                     // point operations kept
  std::vector<ForceConstantOrbit> orbits;          // by increasing |R|
  std::vector<Eigen::Vector3d> R;                  // every lattice vector in the cutoff [L]
  std::vector<Eigen::Matrix3d> Phi;                // its block [E/L^2]
  std::vector<std::vector<std::int32_t>> partner;  // partner[r][i]: atom at mu_i + R[r]
  std::vector<std::vector<Eigen::Vector3d>> vec;   // vec[r][i]: mu_j - mu_i with its image [L]
  double relative_residual = 0;                    // sqrt(sum |f - f_model|^2 / sum |f|^2)
  std::size_t rows = 0;                            // force components fitted
};

// Throws cg::Error when the means are not a monatomic Bravais lattice within the tolerance,
// the cutoff reaches half the box width (images would alias) or the fit is rank deficient.
TdepFit fit_force_constants(const ForceSamples& s, const TdepOptions& opt = {});

// The body of the fitted force constants (see the header comment); temperature from `temperature`.
Body build_tdep_body(const AtomSet& atoms, const TdepFit& fit, double temperature);

// Appends /force_constants to a written body.h5 (docs/schemas/body.md): the lattice vectors R
// [n,3], their blocks Phi [n,3,3], the orbits' representatives, sizes and parameter counts, and
// attributes model = "tdep", cutoff, relative_residual, frames, forces ("trajectory"|"potential").
void write_force_constants(const std::filesystem::path& body_h5, const TdepFit& fit, const ForceSamples& s);

// The mean temperature of the frames [first, end) of an H5MD trajectory: its temperature
// observable, else 2 KE/(k_B (3N - 3)) from the velocities, else 0.
double trajectory_temperature(const std::filesystem::path& traj, long first = 0);

}  // namespace cg::body
