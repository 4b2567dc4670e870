#pragma once
// The bodies cg-pd simulates are cg::body::Body (cg/body/body.hpp), the one body data model of
// the toolchain: a body.h5 from cg-body / cg-homogenize / cg-rescale (read by
// cg::body::read_body) or one made here from a LAMMPS data file of atom_style peri
// ("id type volume density x y z") or a lattice filling a region of a TOML config. Those two
// have no bonds: the engine builds them from its model's horizon (bonds.hpp).
// Node positions are sorted along a Morton (Z-order) curve of x so that bond partners are near
// in memory.
#include <filesystem>
#include <string>
#include <vector>

#include "cg/body/body.hpp"
#include "cg/core/config.hpp"

namespace cg::pd {

using Body = cg::body::Body;

// LAMMPS data file, atom_style peri (3D; mass = density x volume). Throws cg::Error with
// file:line on malformed content.
Body read_lammps_peri_data(const std::filesystem::path& path, const std::string& units);
// Lattice-filled region from the [body] table (keys documented in docs/tools/cg-pd.md).
Body lattice_body(const Config& cfg, const std::string& table, const std::string& units);

// Fills the optional per-node arrays the engine reads with their defaults (ids 1..N, types 1,
// zero velocities, no_fail 0) and the lattice spacing with Body::spacing().
void complete_for_engine(Body& b);

// Sort nodes along a Morton curve of x (cell = lattice spacing). Returns the permutation: new
// index k holds old node perm[k] (cg::body::permute_nodes remaps bonds and family).
std::vector<std::size_t> sort_morton(Body& b);

}  // namespace cg::pd
