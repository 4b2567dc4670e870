#pragma once
// cg-density's stage function: traj.h5 (H5MD) -> density.h5 (docs/schemas/density.md).
// Reads frames one at a time (memory independent of the number of frames; only the datasets the
// requested fields need), computes per-atom statistics (rank 0) and Hardy fields per frame
// (frames distributed over MPI ranks round-robin; rank 0 sums the per-frame fields in frame
// order, so any number of ranks gives the same file), and writes the result atomically with
// provenance (the SHA-256 of the inputs is computed in a background thread meanwhile).
// Mass and number density only (no velocities, no stress, no per-frame output): these fields are
// linear in the stamps, so all frames are stamped into one accumulator and derived once; with MPI
// the ranks' sums are added at the end (the same file as serial up to round-off, ~1e-16 relative).
// Per-frame work then: read positions/images/box into one reused Frame, unwrap and accumulate the
// per-atom statistics (unless statistics.per_atom = false: the stored positions are stamped
// directly), bin atoms, stamp. A cell kernel with half widths of half the grid spacing is a
// histogram (one point per atom; on one thread stamped straight from the positions, no binning).
#include <mpi.h>

#include <filesystem>
#include <string>

#include "cg/core/config.hpp"
#include "cg/io/provenance.hpp"

namespace cg::density {

constexpr int kSchemaVersion = 1;

// The configuration keys with their defaults: config_keys() (cg/density/keys.hpp).

struct DensitySummary {
  std::size_t natoms = 0, frames = 0, points = 0;
  double seconds = 0;
  double atom_stamps = 0, bond_points = 0;  // totals over frames and ranks
  double field_seconds = 0;                 // time spent stamping (neighbours, forces, kernels), summed over ranks
};

// `reference` (conformance) may be empty. Throws UsageError / Error with one-line messages;
// nothing is left at `output` on failure.
DensitySummary run_density(const std::filesystem::path& input, const Config& cfg, const std::filesystem::path& output,
                           io::Provenance prov, MPI_Comm comm = MPI_COMM_WORLD);

}  // namespace cg::density
