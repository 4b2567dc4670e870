#pragma once
// The cg-md run specification (TOML), validated completely before LAMMPS sees it, so that
// a user's mistake is reported with file:line by cg-md rather than by a LAMMPS exit.
//
//   units = "lj"                      # lj | metal | real | si
//   [lattice]  style = "fcc"          # sc | bcc | fcc | diamond | chain (atoms along x)
//              constant = 1.5874      # lattice constant a (length), or density = 1.0 (atoms/volume)
//              replicate = [4, 4, 4]  # unit cells along x y z (chain: [N])
//              basis_types = [1, ...] # optional atom type of each basis atom
//   masses = [1.0]                    # per atom type (mass units)
//   [potential] style = "lj/cut" epsilon sigma cutoff | "morse" d0 alpha r0 cutoff |
//              "eam" | "eam/alloy" | "eam/fs" file (path or name in the LAMMPS potentials
//              folder) elements = [...] | "harmonic" spring (mu, E = mu/2 (r-r0)^2) r0
//              (chain only: nearest-neighbour bonds)
//   [run]      temperature ensemble (nve nvt langevin npt) timestep damping pressure
//              pressure_damping equilibration_steps production_steps sample_every seed
//              forces = false         # store per-atom forces [E/L] per frame (/particles/all/force)
//   [strain]   xx yy zz xy xz yz      # homogeneous strain of the box (and atoms) before the run
//   [lammps]   commands = [...]       # expert: extra LAMMPS commands before the runs
//              input = "in.file"      # expert: a whole LAMMPS input that sets up the system
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "cg/core/config.hpp"

namespace cg::md {

struct PotentialSpec {
  std::string style;  // lj/cut morse eam eam/alloy eam/fs harmonic
  double epsilon = 1, sigma = 1, cutoff = 2.5;
  double d0 = 1, alpha = 1, r0 = 1;
  double spring = 1;
  std::string file;  // resolved absolute path (eam*)
  std::vector<std::string> elements;
  // The potential as a TOML table, as stored in /parameters/potential for later stages.
  std::string to_toml() const;
};

struct MdSpec {
  std::string units = "lj";
  std::string lattice = "fcc";
  double a = 0;  // lattice constant
  std::array<std::int64_t, 3> replicate{1, 1, 1};
  std::vector<int> basis_types;
  std::vector<double> masses;
  PotentialSpec potential;
  double temperature = 0;
  std::string ensemble = "nve";
  double timestep = 0;
  double damping = 0;  // thermostat time constant (time units)
  double pressure = 0;
  double pressure_damping = 0;
  std::int64_t equilibration_steps = 0;
  std::int64_t production_steps = 0;
  std::int64_t sample_every = 1;
  std::int64_t seed = 12345;
  bool forces = false;             // store per-atom forces in the trajectory (cg-body model = "tdep")
  std::array<double, 6> strain{};  // xx yy zz xy xz yz
  std::vector<std::string> extra_commands;
  std::string input_file;  // when set, the lattice/potential keys are not used
  std::string text;        // the resolved spec as TOML (for /parameters/spec)

  bool is_chain() const { return lattice == "chain"; }
  int basis_size() const;
  std::int64_t natoms() const;
  std::int64_t frames() const { return production_steps / sample_every + 1; }
};

// Reads and validates; throws UsageError naming file:line and key.
MdSpec parse_md_spec(const Config& cfg);

// The spec used when cg-md is given no -c: a small fcc Lennard-Jones crystal at T* = 0.1.
const std::string& default_md_spec();

}  // namespace cg::md
