#pragma once
// A bond-based body as a LAMMPS bonded network (atom_style bond, bond_style harmonic), so that
// bodies larger than one machine run on LAMMPS' domain decomposition (`mpirun -np N lmp`).
// The network is the body cg-pd simulates with model pmb_bond: every stored bond q (the body's
// entry i -> j and its mirror j -> i, paired as cg::pd::bonds_from_body pairs them) is a PMB bond
//   c_q = mean over its two entries of |xi| e^T C e (a missing entry counts 0),  r0 = |xi|,
//   node force V_i V_j c_q s, s = (r - r0)/r0,  energy V_i V_j c_q s^2 r0 / 2,
// which is LAMMPS' harmonic bond E = K (r - r0)^2 with K = V_i V_j c_q / (2 r0) [E/L^2]. Atoms
// carry m = rho V (the body's masses) and ids; force densities are not involved (LAMMPS forces
// are node forces V_i f_i, accelerations a = F/m as cg-pd's f/rho).
// Bond types: bonds whose r0 agree within length_tolerance X (X the largest |coordinate| of the
// nodes: the scale of the round-off of any distance computed from them) and whose K agree within
// `tolerance` (relative) share a type with the values of the first one met (sorted by r0, then
// K); atom types likewise by (species, mass within `tolerance`). A bond's force changes by at
// most tolerance |F| from K and by K length_tolerance X from r0, i.e. length_tolerance X/|r - r0|
// relative to it: hence the tight default (45 ulps of X), which still merges rest lengths equal
// to round-off (a perfect crystal's equivalent bonds differ by a few ulps, their K by ~1e-13).
// What is dropped (cg-pd's pmb_bond drops the same): the transverse part of C and the reference
// force f0 (measured by `central_projection`), bond failure, short-range contact. Refused: bonds
// longer than 0.45 of a periodic box length (LAMMPS finds a bond's partner as its closest image,
// so a pair can carry only one bond: replicate the body into a larger box), triclinic boxes
// (cg-pd's central models do not handle them), 1D/2D bodies whose nodes do not share their
// unused coordinates. Bonds of a node to its own periodic image are skipped (no force at a fixed
// box, as cg-pd). 1D/2D bodies run as 3D with the unused directions fixed ('f' boundaries, zero
// velocities: their bond forces have no component there).
#include <Eigen/Dense>

#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "cg/body/body.hpp"

namespace cg::exporter {

struct BondedOptions {
  double tolerance = 1e-12;         // relative, merging K of bond types and masses of atom types
  double length_tolerance = 1e-14;  // merging r0 of bond types, relative to the largest |coordinate|
  // The input deck's run (docs/tools/cg-export.md): time step (0: half the stable estimate),
  // steps, thermo and dump intervals (0: steps / 10 and steps).
  double dt = 0;
  std::int64_t steps = 100;
  std::int64_t thermo_every = 0;
  std::int64_t dump_every = 0;
};

struct BondedNetwork {
  std::vector<std::size_t> bi, bj;    // per LAMMPS bond: its two nodes (body indices)
  std::vector<std::int32_t> btype;    // per bond, 1-based
  std::vector<double> K, r0;          // per bond type [E/L^2], [L]
  std::vector<std::int32_t> atype;    // per node, 1-based
  std::vector<double> mass;           // per atom type [M]
  std::vector<std::int32_t> species;  // per atom type
  double type_change = 0;             // largest relative change of a K or mass by the merging
  double length_change = 0;           // largest relative change of an r0 by the merging
  std::size_t self_image = 0;         // skipped entries joining a node to its own image
  std::size_t unmirrored = 0;         // bonds with one entry only
  double max_r0 = 0;                  // [L]
  double stable_dt = 0;               // min_i sqrt(2 rho_i / (ftm2v sum_j c_q V_j / r0)) [T]
};

BondedNetwork bonded_network(const body::Body& b, const BondedOptions& opt = {});

// LAMMPS data file (atom_style bond, "Bond Coeffs # harmonic" K r0, velocities) and the input
// deck reading it (`data_file` as named in the deck).
void write_bonded_data(std::ostream& o, const body::Body& b, const BondedNetwork& n, const std::string& header);
void write_bonded_input(std::ostream& o, const body::Body& b, const BondedNetwork& n, const BondedOptions& opt,
                        const std::string& data_file, const std::string& header);

// What the central projection changes: the elastic constants of the body (full C and f0 and its
// state term, if any) and of the network's central bonds C_c = (e^T C e) e e^T, f0 = 0, no state
// term (9x9, c_ijkl [E/L^d]), and
// the reference stress the bonds' f0 carry, sigma = (1/V) sum 1/2 V_I V_J f0 (x) xi [E/L^d].
struct CentralProjection {
  Eigen::Matrix<double, 9, 9> full, central;
  Eigen::Matrix3d prestress = Eigen::Matrix3d::Zero();
  double max_residual_force = 0;  // max_K |dU/dy_K| of U's f0 term at the reference [E/L], dropped with f0
  std::string text() const;       // cubic averages C11 C12 C44 of both, and the pre-stress
};
CentralProjection central_projection(const body::Body& b);

}  // namespace cg::exporter
