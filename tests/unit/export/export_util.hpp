#pragma once
// Helpers of the export tests: fcc Lennard-Jones crystals made by LAMMPS (the independent
// reference) turned into cg-body bodies, and a LAMMPS dump reader.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cg/body/body.hpp"
#include "unit/potential/lammps_ref.hpp"

namespace cg::exporter::test {

constexpr double kA = 1.5496;  // fcc lattice constant near zero pressure for lj/cut 2.5
inline const char* kLj = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
inline const std::vector<std::string> kLjPair = {"pair_style lj/cut 2.5", "pair_coeff * * 1.0 1.0"};

// An n^3-cell fcc crystal (lj units), atoms displaced at random by up to `jitter` (seeded).
inline std::vector<std::string> fcc(int n, double jitter, int ntypes = 1, bool periodic = true) {
  char lat[64];
  std::snprintf(lat, sizeof lat, "lattice fcc %.17g", 4.0 / (kA * kA * kA));
  const std::string N = std::to_string(n);
  std::vector<std::string> c = {"units lj",
                                "atom_style atomic",
                                periodic ? "boundary p p p" : "boundary s s s",
                                lat,
                                "region box block 0 " + N + " 0 " + N + " 0 " + N + " units lattice",
                                "create_box " + std::to_string(ntypes) + " box",
                                "create_atoms 1 box"};
  for (int t = 1; t <= ntypes; ++t) c.push_back("mass " + std::to_string(t) + " 1.0");
  if (ntypes > 1) c.push_back("set type 1 type/fraction 2 0.5 4321");
  if (jitter > 0) {
    char d[128];
    std::snprintf(d, sizeof d, "displace_atoms all random %.17g %.17g %.17g 12345 units box", jitter, jitter, jitter);
    c.push_back(d);
  }
  return c;
}

// Per-atom statistics of LAMMPS' atoms: exact positions, or covariance `var` I per atom.
inline body::AtomSet atoms_of(const cg::testing::LammpsRef& ref, const std::string& potential, double var = 0) {
  body::AtomSet a;
  a.units = "lj";
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  for (std::size_t k = 0; k < ref.natoms(); ++k)
    a.covariance[9 * k] = a.covariance[9 * k + 4] = a.covariance[9 * k + 8] = var;
  a.mass.assign(ref.natoms(), 1.0);
  a.species = ref.type;
  a.potential = potential;
  return a;
}

inline std::vector<std::string> plus(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The command line running `mpirun -np n lmp -in input` (log log.lammps) in dir. The embedded
// LAMMPS of earlier tests made this process an MPI singleton, whose PMIx/Open MPI variables
// would make the child mpirun fail: it starts from a clean environment.
inline std::string mpirun_lmp(const std::filesystem::path& dir, int n, const std::string& input) {
  const char* path = std::getenv("PATH");
  return "cd '" + dir.string() + "' && env -i PATH='" + (path ? path : "/usr/bin:/bin") +
         "' HOME=/tmp OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -np " + std::to_string(n) +
         " --oversubscribe lmp -in " + input + " -log log.lammps -screen none";
}

// Frames of a LAMMPS text dump (dump custom ... sort id): step -> rows of numbers.
inline std::map<long, std::vector<std::vector<double>>> read_dump(const std::string& path) {
  std::map<long, std::vector<std::vector<double>>> frames;
  std::ifstream in(path);
  std::string line;
  long step = -1;
  bool atoms = false;
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: TIMESTEP", 0) == 0) {
      std::getline(in, line);
      step = std::stol(line);
      atoms = false;
      continue;
    }
    if (line.rfind("ITEM: ATOMS", 0) == 0) {
      atoms = true;
      continue;
    }
    if (line.rfind("ITEM:", 0) == 0) {
      atoms = false;
      continue;
    }
    if (!atoms) continue;
    std::istringstream ls(line);
    std::vector<double> v;
    for (double x; ls >> x;) v.push_back(x);
    frames[step].push_back(v);
  }
  return frames;
}

}  // namespace cg::exporter::test
