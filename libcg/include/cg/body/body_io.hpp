#pragma once
// body.h5 (docs/schemas/body.md, schema_version 1) and the readers of cg-body's inputs.
//   write_body  : the whole Body plus /provenance; the caller passes the temporary path of an
//                 io::AtomicOutput and commits it.
//   read_body   : refuses files without schema_version 1 or with inconsistent sizes.
//   read_atom_set_density    : per-atom statistics from density.h5 (docs/schemas/density.md),
//                              through density's one reader (cg::density::read_density_atoms).
//   read_atom_set_trajectory : one frame of an H5MD trajectory as exact positions (T = 0
//                              statistics: covariance zero), with the potential cg-md recorded.
#include <filesystem>
#include <string>

#include "cg/body/body.hpp"
#include "cg/io/provenance.hpp"

namespace cg::body {

constexpr int kBodySchemaVersion = 1;

void write_body(const std::filesystem::path& path, const Body& b, const io::Provenance& prov);
// Reads a body.h5: the files cg-body, cg-homogenize and cg-rescale write, and the minimal
// hand-made subset docs/schemas/body.md lists (nodes only; bonds given by partners and a
// scalar or tensor micromodulus; no family). Validates everything (validate()).
Body read_body(const std::filesystem::path& path);
// The unit style of a body.h5 (its root attribute units), without reading the rest.
std::string read_body_units(const std::filesystem::path& path);

// Piecewise-linear force-versus-stretch tables of the bonds of a T = 0 pair body (body.h5
// /bonds/family and /bonds/tables; cg-pd's `table` model): empty `family` when the body has
// none (EAM, thermal covariances, grid bodies, too many distinct bonds).
struct BondTables {
  std::vector<std::int32_t> family;  // per bond: its table
  std::size_t tables = 0, samples = 0;
  std::vector<double> stretch, force;  // [tables, samples] row-major; force [E/L^(2d+1)]
};
BondTables bond_force_tables(const Body& b);

AtomSet read_atom_set_density(const std::filesystem::path& path);
AtomSet read_atom_set_trajectory(const std::filesystem::path& path, long frame = -1);
// Dispatch on content: H5MD (/h5md present) or density.h5.
AtomSet read_atom_set(const std::filesystem::path& path, long frame = -1);

}  // namespace cg::body
