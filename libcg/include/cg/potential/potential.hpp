#pragma once
// Central interatomic potentials in LAMMPS' forms and units (energy E, length L of the run).
//   pair part      phi_ij(r)                                   [E]
//   EAM only       E_i = F_i(rho_i) + 1/2 sum_j phi_ij(r_ij),  rho_i = sum_j rho_{j->i}(r_ij)
// Every radial function is returned with its first and second derivative (Radial: v, d1, d2),
// so callers get energy, the LAMMPS force scalar fpair = -dE/dr / r, and curvature.
// The pairwise central force decomposition of EAM used for the Hardy stress is
//   dE/dr_ab = F'(rho_a) rho_{b->a}'(r) + F'(rho_b) rho_{a->b}'(r) + phi'(r)   [E/L].
//
// Construction from the TOML table cg-md stores in /parameters/potential of traj.h5:
//   style = "lj/cut"   epsilon [E], sigma [L], cutoff [L], shift = false (pair_modify shift)
//   style = "morse"    d0 [E], alpha [1/L], r0 [L], cutoff [L], shift = false
//   style = "harmonic" spring mu [E/L^2], r0 [L]   (nearest neighbours of a chain in id order)
//   style = "table"    file (absolute path), keyword, cutoff [L] (optional, default table end)
//   style = "eam"      file (funcfl; every type uses it)
//   style = "eam/alloy" | "eam/fs"  file (setfl / fs), elements = ["Cu", ...] (one per type)
// A table `[potential]` wrapping these keys is accepted too. Non-central styles (three-body,
// bond-order, MEAM) are refused with a message saying why.
#include <memory>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/core/registry.hpp"

namespace cg::potential {

// A radial function value and its first two derivatives with respect to its argument.
struct Radial {
  double v = 0, d1 = 0, d2 = 0;
};

// Which pairs interact.
enum class Topology {
  cutoff,  // every pair closer than cutoff() (with periodic images)
  chain    // consecutive atoms in id order (plus last-first when periodic in x)
};

class Potential {
 public:
  virtual ~Potential() = default;
  virtual std::string style() const = 0;
  // Largest interaction distance [L].
  virtual double cutoff() const = 0;
  virtual Topology topology() const { return Topology::cutoff; }
  // True for EAM-like potentials (density() and embedding() are meaningful).
  virtual bool embedded() const { return false; }
  // Number of atom types the potential covers (0 = any).
  virtual int ntypes() const { return 0; }
  // Pair potential between types ti, tj (LAMMPS types, 1-based) at distance r [E, E/L, E/L^2].
  virtual Radial pair(int ti, int tj, double r) const = 0;
  // EAM: electron density at an atom of type ti due to a neighbour of type tj at distance r.
  virtual Radial density(int ti, int tj, double r) const;
  // EAM: embedding energy of an atom of type ti at density rho [E].
  virtual Radial embedding(int ti, double rho) const;
  // The TOML table this potential was built from (stored again in density.h5).
  const std::string& toml() const { return toml_; }
  void set_toml(std::string t) { toml_ = std::move(t); }

  // LAMMPS' force scalar for the pair part: -phi'(r)/r [E/L^2].
  double fpair(int ti, int tj, double r) const { return -pair(ti, tj, r).d1 / r; }

 private:
  std::string toml_;
};

// The registry of styles (cg/core/registry.hpp; --list-potentials): each builds its potential from
// the keys below a prefix ("" or "potential."). Adding a style is adding an entry in potential.cpp.
using PotentialFactory = std::unique_ptr<Potential> (*)(const Config& cfg, const std::string& prefix);
const Registry<PotentialFactory>& potential_styles();
std::string list_styles_text();

// Build from a configuration; keys are read from `prefix` ("" or "potential.").
// Calls nothing on unknown keys: the caller decides (use make_potential_from_toml for a
// standalone table, which rejects unknown keys itself).
std::unique_ptr<Potential> make_potential(const Config& cfg, const std::string& prefix = "");
// Build from TOML text (e.g. traj.h5:/parameters/potential); `source` names it in errors.
std::unique_ptr<Potential> make_potential_from_toml(const std::string& toml_text, const std::string& source);

// The TOML table of the potential LAMMPS' pair commands define: the last pair_style with its
// pair_coeff (one for every type pair, "* *") and pair_modify shift. Styles lj/cut, morse,
// eam, eam/alloy, eam/fs, table linear; files by name are looked up in LAMMPS' potentials
// folder. `lines` are the commands (other lines are ignored), `source` names them in errors
// (source:line). Throws cg::UsageError for what cannot be represented.
std::string toml_from_lammps(const std::vector<std::string>& lines, const std::string& source);
// The lines of a LAMMPS input file, with every line but pair_style/pair_coeff/pair_modify
// blanked (so line numbers stay).
std::vector<std::string> pair_commands_of_file(const std::string& path);

}  // namespace cg::potential
