#pragma once
// Dispersion tables (docs/schemas/dispersion.md) and the comparison of sources.
//   CSV: header `source,path,k,branch,omega,...` (k [1/L] cumulative path length, omega [1/T]
//        angular frequency of the run's units; path = the path segment, e.g. "G-X"), one row per
//        point and branch, plus frequency_THz (metal, real, si: nu = omega / 2 pi in THz), label,
//        reduced k (kr1 kr2 kr3 of the path's cell), Cartesian q, omega_error, linewidth (empty
//        where a source has none).
//   HDF5: /sources/<name>/{k, q, reduced, segment, label, omega, ...} with units, /path,
//        /comparison, /provenance; root attributes schema_version = 1, format = cg-dispersion.
//   band.yaml: phonopy's format (read by phonopy-bandplot): frequency nu = omega / 2 pi (THz
//        for metal, real and si; 1/T otherwise), distance = k / 2 pi (phonopy's reciprocal
//        lattice carries no 2 pi), q-position in reduced coordinates of the path's cell.
// Comparison: at every point of a source with |q| <= k_max (0: all), the frequencies of source
// and reference are sorted ascending (band i = the i-th lowest; robust at crossings and for
// sources without connected branches) and the reference is interpolated linearly in k within
// the segment; relative error |omega - omega_ref| / omega_ref where omega_ref > 1e-6 of the
// reference's maximum (acoustic zeros at q = 0 are skipped).
#include <filesystem>
#include <string>
#include <vector>

#include "cg/dispersion/dynamics.hpp"
#include "cg/dispersion/path.hpp"
#include "cg/io/provenance.hpp"

namespace cg::dispersion {

struct ComparisonRow {
  std::string source;
  std::size_t band = 0;
  std::size_t npoints = 0;
  double max_rel = 0, rms_rel = 0;
  double k_at_max = 0;  // [1/L]
  double k_limit = 0;   // [1/L] the |q| up to which this source was compared (0: every point)
};

struct Comparison {
  std::string reference;
  double k_max = 0;  // [1/L], 0: every point
  std::vector<ComparisonRow> rows;
  std::string table() const;  // aligned text table with a header line
};

Comparison compare(const std::vector<Curve>& curves, const std::string& reference, double k_max);

void write_csv(const std::filesystem::path& file, const std::vector<Curve>& curves, const BrillouinPath& path);
void write_h5(const std::filesystem::path& file, const std::vector<Curve>& curves, const BrillouinPath& path,
              const Comparison* comparison, const io::Provenance& prov);
void write_band_yaml(const std::filesystem::path& file, const Curve& curve, const BrillouinPath& path);

// THz per (1/T) of the unit style (0 for lj: no physical time unit).
double thz_per_inverse_time(const std::string& units);

}  // namespace cg::dispersion
