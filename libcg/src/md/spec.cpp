#include "cg/md/spec.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/md/keys.hpp"
#include "cg/md/lammps_session.hpp"

namespace cg::md {
namespace fs = std::filesystem;

namespace {

std::string quote(const std::string& s) { return "\"" + s + "\""; }

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  std::string s = o.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// Elements listed on line 4 of a setfl (eam/alloy, eam/fs) file.
std::vector<std::string> setfl_elements(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int i = 0; i < 4 && std::getline(in, line); ++i) {
  }
  std::istringstream ls(line);
  int n = 0;
  ls >> n;
  std::vector<std::string> els;
  std::string e;
  while (ls >> e) els.push_back(e);
  if (n <= 0 || static_cast<int>(els.size()) < n) return {};
  els.resize(n);
  return els;
}

}  // namespace

std::string PotentialSpec::to_toml() const {
  std::ostringstream o;
  o << "style = " << quote(style) << "\n";
  if (style == "lj/cut")
    o << "epsilon = " << num(epsilon) << "\nsigma = " << num(sigma) << "\ncutoff = " << num(cutoff) << "\n";
  if (style == "morse")
    o << "d0 = " << num(d0) << "\nalpha = " << num(alpha) << "\nr0 = " << num(r0) << "\ncutoff = " << num(cutoff)
      << "\n";
  if (style == "harmonic") o << "spring = " << num(spring) << "\nr0 = " << num(r0) << "\n";
  if (style.rfind("eam", 0) == 0) {
    o << "file = " << quote(file) << "\n";
    if (!elements.empty()) {
      o << "elements = [";
      for (std::size_t i = 0; i < elements.size(); ++i) o << (i ? ", " : "") << quote(elements[i]);
      o << "]\n";
    }
  }
  return o.str();
}

int MdSpec::basis_size() const {
  if (lattice == "sc" || lattice == "chain") return 1;
  if (lattice == "bcc") return 2;
  if (lattice == "fcc") return 4;
  return 8;  // diamond
}

std::int64_t MdSpec::natoms() const {
  if (is_chain()) return replicate[0];
  return basis_size() * replicate[0] * replicate[1] * replicate[2];
}

const std::string& default_md_spec() {
  static const std::string s =
      R"(# cg-md built-in default: fcc Lennard-Jones crystal, 4x4x4 cells (256 atoms), T* = 0.1.
units = "lj"
masses = [1.0]

[lattice]
style = "fcc"
density = 1.0
replicate = [4, 4, 4]

[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5

[run]
temperature = 0.1
ensemble = "langevin"
timestep = 0.005
damping = 0.5
equilibration_steps = 1000
production_steps = 2000
sample_every = 100
seed = 4928459
)";
  return s;
}

namespace {

// [lattice] and masses: the crystal cg-md builds; returns the number of atom types.
int parse_lattice(const Config& c, MdSpec& s) {
  s.lattice = c.get_choice("lattice.style", {"sc", "bcc", "fcc", "diamond", "chain"});
  const bool has_a = c.has("lattice.constant"), has_rho = c.has("lattice.density");
  if (has_a == has_rho)
    c.fail("lattice", "give exactly one of 'constant' (lattice constant) or 'density' (atoms per volume)");
  if (has_a)
    s.a = c.get_double("lattice.constant", Range::positive());
  else
    s.a = std::cbrt(s.basis_size() / c.get_double("lattice.density", Range::positive()));
  if (s.is_chain() && has_rho) s.a = 1.0 / c.get_double("lattice.density", Range::positive());
  const auto rep = c.get_ints("lattice.replicate", Range::at_least(0));
  if (rep.size() != (s.is_chain() ? 1u : 3u))
    c.fail("lattice.replicate", s.is_chain() ? "a chain takes one count: [N]" : "expected three counts [nx, ny, nz]");
  double atoms = s.basis_size();
  for (std::size_t i = 0; i < rep.size(); ++i) {
    s.replicate[i] = rep[i];
    atoms *= static_cast<double>(rep[i]);
  }
  if (atoms > 2147483647.0)  // LAMMPS' atom ids (tagint) are 32-bit in the OS build
    c.fail("lattice.replicate", "the system would have " + format_value(atoms) + " atoms, more than LAMMPS' 2^31 - 1");
  if (s.natoms() == 0) c.fail("lattice.replicate", "the system has zero atoms");
  if (s.is_chain() && s.replicate[0] < 3) c.fail("lattice.replicate", "a periodic chain needs at least 3 atoms");
  if (c.has("lattice.basis_types")) {
    for (auto t : c.get_ints("lattice.basis_types", Range::at_least(1))) s.basis_types.push_back(static_cast<int>(t));
    if (static_cast<int>(s.basis_types.size()) != s.basis_size())
      c.fail("lattice.basis_types",
             "the " + s.lattice + " lattice has " + std::to_string(s.basis_size()) + " basis atoms");
  }
  int ntypes = 1;
  for (int t : s.basis_types) ntypes = std::max(ntypes, t);
  s.masses = c.get_doubles("masses", Range::positive());
  if (static_cast<int>(s.masses.size()) != ntypes)
    c.fail("masses", "expected " + std::to_string(ntypes) + " mass(es), one per atom type, got " +
                         std::to_string(s.masses.size()));
  return ntypes;
}

// [potential] of a built crystal with `ntypes` atom types.
void parse_potential(const Config& c, MdSpec& s, int ntypes) {
  auto& p = s.potential;
  p.style = c.get_choice("potential.style", {"lj/cut", "morse", "eam", "eam/alloy", "eam/fs", "harmonic"});
  if (p.style == "lj/cut") {
    p.epsilon = c.get_double("potential.epsilon", Range::positive());
    p.sigma = c.get_double("potential.sigma", Range::positive());
    p.cutoff = c.get_double("potential.cutoff", 2.5 * p.sigma, Range::positive());
  } else if (p.style == "morse") {
    p.d0 = c.get_double("potential.d0", Range::positive());
    p.alpha = c.get_double("potential.alpha", Range::positive());
    p.r0 = c.get_double("potential.r0", Range::positive());
    p.cutoff = c.get_double("potential.cutoff", Range::positive());
  } else if (p.style == "harmonic") {
    if (!s.is_chain()) c.fail("potential.style", "'harmonic' springs need lattice.style = \"chain\"");
    p.spring = c.get_double("potential.spring", Range::positive());
    p.r0 = c.get_double("potential.r0", s.a, Range::positive());
  } else {
    if (s.units != "metal") c.fail("potential.style", "EAM potential files are in metal units; set units = \"metal\"");
    std::string f = c.get_string("potential.file");
    if (!fs::is_regular_file(f)) {
      const fs::path alt = fs::path(lammps_potentials_dir()) / f;
      if (fs::path(f).is_relative() && fs::is_regular_file(alt))
        f = alt.string();
      else
        c.fail("potential.file", "no such potential file '" + f + "' (also looked in " + lammps_potentials_dir() + ")");
    }
    p.file = fs::absolute(f).string();
    if (p.style != "eam") {
      p.elements = c.get_strings("potential.elements");
      if (static_cast<int>(p.elements.size()) != ntypes)
        c.fail("potential.elements", "expected one element per atom type (" + std::to_string(ntypes) + ")");
      const auto in_file = setfl_elements(p.file);
      if (in_file.empty()) c.fail("potential.file", "'" + p.file + "' is not a setfl file (no element list on line 4)");
      for (const auto& e : p.elements)
        if (std::find(in_file.begin(), in_file.end(), e) == in_file.end())
          c.fail("potential.elements", "element '" + e + "' is not in " + p.file);
    }
  }
  if (s.is_chain() && p.style != "harmonic" && p.style != "lj/cut" && p.style != "morse")
    c.fail("potential.style", "a chain takes harmonic, lj/cut or morse");
}

// [run] and [strain].
void parse_run(const Config& c, MdSpec& s, const UnitSystem& u) {
  s.temperature = c.get_double("run.temperature");
  s.ensemble = c.get_choice("run.ensemble");
  s.timestep = c.get_double("run.timestep", u.default_dt, Range::positive());
  s.damping = c.get_double("run.damping", 100 * s.timestep, Range::positive());
  s.pressure = c.get_double("run.pressure");
  s.pressure_damping = c.get_double("run.pressure_damping", 1000 * s.timestep, Range::positive());
  if (s.ensemble == "npt" && s.is_chain()) c.fail("run.ensemble", "npt is not available for a 1D chain");
  if ((s.ensemble == "nvt" || s.ensemble == "npt") && s.temperature <= 0)
    c.fail("run.temperature", "a thermostat needs a temperature > 0");
  s.equilibration_steps = c.get_int("run.equilibration_steps");
  s.production_steps = c.get_int("run.production_steps");
  s.sample_every =
      c.get_int("run.sample_every", std::max<std::int64_t>(1, s.production_steps / 10), Range::at_least(1));
  if (s.production_steps % s.sample_every != 0)
    c.fail("run.sample_every", "must divide run.production_steps (" + std::to_string(s.production_steps) + ")");
  s.seed = c.get_int("run.seed");
  s.forces = c.get_bool("run.forces");
  const char* names[6] = {"xx", "yy", "zz", "xy", "xz", "yz"};
  for (int i = 0; i < 6; ++i) {
    s.strain[i] = c.get_double(std::string("strain.") + names[i]);
  }
  if (s.is_chain() && (s.strain[1] || s.strain[2] || s.strain[3] || s.strain[4] || s.strain[5]))
    c.fail("strain", "a chain can only be strained along x (strain.xx)");
}

}  // namespace

MdSpec parse_md_spec(const Config& c) {
  c.ensure_bound(spec_keys());
  MdSpec s;
  s.units = c.get_choice("units");
  const UnitSystem& u = units(s.units);
  if (c.has("lammps.input")) {
    s.input_file = c.get_string("lammps.input");
    if (!fs::is_regular_file(s.input_file)) c.fail("lammps.input", "no such file '" + s.input_file + "'");
    s.input_file = fs::absolute(s.input_file).string();
  } else {
    parse_potential(c, s, parse_lattice(c, s));
  }
  parse_run(c, s, u);
  if (c.has("lammps.commands")) s.extra_commands = c.get_strings("lammps.commands");
  c.reject_unknown();
  s.text = c.dump();
  return s;
}

}  // namespace cg::md
