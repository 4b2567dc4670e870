#pragma once
// Reading density.h5 (docs/schemas/density.md) for the next stages: the per-atom statistics,
// box, units and potential — the data cg-body builds the statistical PD body from.
#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "cg/io/trajectory.hpp"

namespace cg::density {

struct DensityAtoms {
  std::string units;      // lj, metal, real, si
  std::string potential;  // TOML table (cg::potential::make_potential_from_toml)
  Box box;                // mean box of the frames used
  std::vector<std::int64_t> id;
  std::vector<std::int32_t> species;  // LAMMPS types, 1-based
  std::vector<double> mass;           // [M]
  std::vector<double> mean;           // 3N mean positions [L]
  std::vector<double> covariance;     // 9N, row-major 3x3 per atom [L^2]
  std::vector<double> stderr_mean;    // 3N [L]
  std::int64_t frames_used = 0;
  int dimension = 3;       // /parameters/dimension (3 when absent)
  double temperature = 0;  // /parameters/temperature: mean temperature of the frames (0 when absent)
  std::size_t natoms() const { return id.size(); }
  Eigen::Vector3d mean_of(std::size_t k) const { return {mean[3 * k], mean[3 * k + 1], mean[3 * k + 2]}; }
  Eigen::Matrix3d covariance_of(std::size_t k) const;
};

// The one reader of density.h5's per-atom statistics (cg-body reads them through it). Throws
// cg::Error naming the file and dataset when something is missing, the schema version is not
// supported, or the file holds fields only (statistics.per_atom = false).
DensityAtoms read_density_atoms(const std::filesystem::path& path);

}  // namespace cg::density
