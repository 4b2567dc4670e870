#pragma once
// A peridynamic body: nodes with reference positions x0 (length), volumes V (length^3) and
// mass densities rho (mass/length^3); node mass m = rho V. Node fields are stored as separate
// arrays (structure of arrays; positions interleaved xyz), nodes sorted along a Morton
// (Z-order) curve of x0 so that bond partners are near in memory.
// Sources: a body.h5 (docs/schemas/body-input.md), a LAMMPS data file of atom_style peri
// ("id type volume density x y z"), or a lattice filling a region of a TOML config.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "cg/core/config.hpp"
#include "cg/io/trajectory.hpp"

namespace cg::pd {

// Per-bond data a body.h5 may supply (CSR over the nodes, directed: i->j and j->i both listed).
struct BodyBonds {
  std::vector<std::int64_t> offsets;      // N+1
  std::vector<std::int32_t> partners;     // nnz, 0-based node indices
  std::vector<double> micromodulus;       // nnz or empty (force/length^6 per unit stretch)
  std::vector<std::int32_t> family;       // nnz or empty: index into the force tables
  std::vector<std::vector<double>> table_stretch;  // per family: stretch samples (ascending)
  std::vector<std::vector<double>> table_force;    // per family: bond force density f(s)
  bool empty() const { return offsets.empty(); }
};

struct Body {
  std::string units = "si";
  std::vector<std::int64_t> id;   // N, node ids (as in the input)
  std::vector<std::int32_t> type; // N, 1-based types
  std::vector<double> x0;         // 3N reference positions
  std::vector<double> v0;         // 3N initial velocities (zero unless given)
  std::vector<double> volume;     // N
  std::vector<double> density;    // N
  std::vector<std::uint8_t> no_fail;  // N, 1 = bonds of this node never break
  Box box;                        // periodic flags and extent (non-periodic dims: bounding box)
  double lattice_spacing = 0;     // lc of LAMMPS' partial-volume rule (length)
  BodyBonds bonds;                // optional, from body.h5
  std::string source;             // description of where it came from

  std::size_t size() const { return id.size(); }
  double mass(std::size_t i) const { return density[i] * volume[i]; }
};

// Checks sizes and values (finite positions, positive volumes and densities, unique ids);
// throws cg::Error naming `where` and the offending node.
void validate(const Body& b, const std::string& where);

// LAMMPS data file, atom_style peri. Throws cg::Error with file:line on malformed content.
Body read_lammps_peri_data(const std::filesystem::path& path, const std::string& units);
// body.h5 (docs/schemas/body-input.md).
Body read_body_h5(const std::filesystem::path& path);
// Lattice-filled region from the [body] table (keys documented in docs/tools/cg-pd.md).
Body lattice_body(const Config& cfg, const std::string& table, const std::string& units);

// Sort nodes along a Morton curve of x0 (cell = lattice spacing or mean spacing). Returns the
// permutation: new index k holds old node perm[k]. Body bonds are remapped.
std::vector<std::size_t> sort_morton(Body& b);

}  // namespace cg::pd
