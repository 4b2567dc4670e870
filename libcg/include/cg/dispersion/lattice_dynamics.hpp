#pragma once
// Force constants [E/L^2] of crystals and PD bodies (the input of dynamics.hpp).
//
// PD body (any body.h5: atomistic, homogenized, rescaled): the linearized bond model
//   rho_I u''_I = sum_J V_J C_IJ (u_J - u_I)    (f0 is a constant force density: no dynamics)
// i.e. m_I u''_I = -sum_J Phi_IJ u_J with Phi_IJ = -V_I V_J C_IJ per bond (and its periodic
// image, d = zeta_IJ) and the on-site block from the sum rule. m_I = rho_I V_I is the node mass.
// Bloch analysis: the nodes are reduced to the lattice of the body's own periodicity (found from
// positions, masses, volumes and per-node bond invariants; dynamics.hpp), so a grid body whose
// period is one node has d branches and an atomistic body of an n-atom cell has n d.
// For an atomistic pair-potential body at T = 0, V_I V_J C_IJ is the Hessian of the pair
// potential: Phi_IJ are the exact atomistic force constants; for EAM bodies cg-body's
// C = -sym(Phi_IJ)/(V_I V_J) (exact where Phi_IJ is symmetric: centrosymmetric sites).
//
// Crystal of a cg-md spec, analytically: the spec's lattice (strain included) as T = 0 atoms in
// one conventional cell (a chain: 3 atoms) with periodic images, through cg-body's force
// constants (cg::body::build_body): pair potentials and EAM.
//
// Crystal of a cg-md spec, by central finite displacements through the embedded LAMMPS:
//   Phi_{a alpha, j beta} = -(F_{j beta}(+h e_alpha on a) - F_{j beta}(-h e_alpha on a)) / (2 h)
// on the spec's supercell (or `supercell`), for one atom a per basis site; every other atom j
// gives the term with d = the shortest image(s) of x_j - x_a in the supercell (equal shares
// between equally short images, as phonopy does). Exact at wave vectors commensurate with the
// supercell; elsewhere the supercell must exceed twice the force-constant range. Error O(h^2).
// Cost: 2 d n_basis LAMMPS force evaluations, O(N) memory.
#include <array>
#include <cstdint>
#include <string>

#include "cg/body/body.hpp"
#include "cg/dispersion/dynamics.hpp"
#include "cg/md/spec.hpp"

namespace cg::dispersion {

struct BodyLatticeOptions {
  std::string cell = "auto";      // auto: the body's own period | box: the whole body is one cell
  double tolerance = 0;           // position tolerance [L]; 0: default_tolerance
  double class_tolerance = 1e-6;  // relative tolerance of per-node invariants (mass, volume, bonds)
  std::string where = "body";
};

// The lattice of a body's nodes (periodicity of positions, masses, volumes and bond invariants).
LatticeMap body_lattice(const body::Body& b, const BodyLatticeOptions& opt);
ForceConstants body_force_constants(const body::Body& b, const BodyLatticeOptions& opt);

// The masses LAMMPS runs the spec with: pair_style eam* takes them from the potential file
// (a warning says so when they differ from the spec's `masses`); otherwise `masses`.
std::vector<double> lammps_masses(const md::MdSpec& spec);
// T = 0 atoms of the spec's crystal (masses as LAMMPS uses them): `cells` conventional cells per axis (strain applied
// as cg-md does), the potential as a TOML table. Throws UsageError for lammps.input specs.
body::AtomSet spec_atoms(const md::MdSpec& spec, const std::array<std::int64_t, 3>& cells);
ForceConstants analytic_force_constants(const md::MdSpec& spec);

struct FdOptions {
  double displacement = 0;                         // h [L]; 0: 1e-3 x nearest-neighbour distance
  std::array<std::int64_t, 3> supercell{0, 0, 0};  // 0: the spec's replicate
  std::string where = "source";
};
ForceConstants finite_displacement_force_constants(const md::MdSpec& spec, const FdOptions& opt);

// The cg-md spec recorded in a trajectory (/parameters/spec), validated like cg-md does.
md::MdSpec spec_from_trajectory(const std::string& path);

}  // namespace cg::dispersion
