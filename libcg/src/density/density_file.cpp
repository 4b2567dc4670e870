#include "cg/density/density_file.hpp"

#include <cmath>

#include "cg/core/error.hpp"
#include "cg/density/run.hpp"
#include "cg/io/hdf5.hpp"

namespace cg::density {

Eigen::Matrix3d DensityAtoms::covariance_of(std::size_t k) const {
  Eigen::Matrix3d c;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) c(a, b) = covariance[9 * k + 3 * a + b];
  return c;
}

namespace {
// Per-atom values as they enter: "file:/atoms/<dataset>: atom id N: what (value)".
void check_atoms(const h5::Group& r, const DensityAtoms& d) {
  if (d.natoms() == 0) throw Error(r.where("atoms/mass") + ": no atoms");
  auto bad = [&](const char* ds, std::size_t k, const std::string& what) {
    throw Error(r.where(std::string("atoms/") + ds) + ": atom id " + std::to_string(d.id[k]) + ": " + what);
  };
  for (std::size_t k = 0; k < d.natoms(); ++k) {
    if (k > 0 && d.id[k] <= d.id[k - 1]) bad("id", k, "ids are not ascending and unique");
    if (!(d.mass[k] > 0) || !std::isfinite(d.mass[k]))
      bad("mass", k, "mass must be positive and finite (got " + format_value(d.mass[k]) + ")");
    if (d.species[k] < 1) bad("species", k, "type " + std::to_string(d.species[k]) + " is not a LAMMPS type (>= 1)");
    for (std::size_t c = 0; c < 3; ++c)
      if (!std::isfinite(d.mean[3 * k + c]))
        bad("mean_position", k, "not finite (" + format_value(d.mean[3 * k + c]) + ")");
    for (std::size_t c = 0; c < 9; ++c)
      if (!std::isfinite(d.covariance[9 * k + c]))
        bad("covariance", k, "not finite (" + format_value(d.covariance[9 * k + c]) + ")");
    for (std::size_t c = 0; c < 3 && !d.stderr_mean.empty(); ++c) {
      const double e = d.stderr_mean[3 * k + c];  // NaN: fewer than 2 blocks (documented)
      if (std::isinf(e) || e < 0)
        bad("stderr_position", k, "must be >= 0, or NaN with fewer than 2 blocks (got " + format_value(e) + ")");
    }
  }
}
}  // namespace

DensityAtoms read_density_atoms(const std::filesystem::path& path) {
  auto f = h5::File::open_read(path);
  const auto& r = f.root();
  if (!r.has_attr("schema_version")) throw Error(path.string() + ": not a density.h5 file (no schema_version)");
  const auto v = r.attr_int("schema_version");
  if (v != kSchemaVersion)
    throw Error(path.string() + ": density.h5 schema version " + std::to_string(v) + " is not supported (expected " +
                std::to_string(kSchemaVersion) + ")");
  DensityAtoms d;
  if (!r.exists("atoms")) throw Error(path.string() + ": no /atoms group (per-atom statistics)");
  const h5::Group at = r.open("atoms");
  if (!at.exists("mean_position") && at.has_attr("statistics") && at.attr_string("statistics") == "none")
    throw Error(path.string() +
                ": written by cg-density with statistics.per_atom = false (fields only, no per-atom statistics to "
                "build a body from)");
  d.units = r.read_string("parameters/units");
  if (r.exists("parameters/potential")) d.potential = r.read_string("parameters/potential");
  if (r.exists("parameters/dimension")) {
    const auto dim = r.read_scalar<std::int64_t>("parameters/dimension");
    if (dim < 1 || dim > 3)
      throw Error(r.where("parameters/dimension") + ": must be 1, 2 or 3 (got " + std::to_string(dim) + ")");
    d.dimension = static_cast<int>(dim);
  }
  if (r.exists("parameters/temperature")) d.temperature = r.read_scalar<double>("parameters/temperature");
  if (!(d.temperature >= 0) || !std::isfinite(d.temperature))
    throw Error(r.where("parameters/temperature") + ": must be finite and >= 0 (got " + format_value(d.temperature) +
                ")");
  if (r.exists("parameters/frames_used")) d.frames_used = r.read_scalar<std::int64_t>("parameters/frames_used");
  if (d.frames_used < 0)
    throw Error(r.where("parameters/frames_used") + ": negative (" + std::to_string(d.frames_used) + ")");
  const auto e = r.read<double>("box/edges");
  const auto o = r.read<double>("box/offset");
  const auto p = r.read<std::uint8_t>("box/periodic");
  if (e.size() != 9 || o.size() != 3 || p.size() != 3) throw Error(r.where("box") + ": malformed box");
  Eigen::Matrix3d h;
  for (int row = 0; row < 3; ++row)
    for (int c = 0; c < 3; ++c) h(c, row) = e[3 * row + c];
  d.box = Box::from_h(h, {o[0], o[1], o[2]});
  d.box.periodic = {p[0] != 0, p[1] != 0, p[2] != 0};
  d.box.check(r.where("box"));
  d.mass = r.read<double>("atoms/mass");
  const std::size_t N = d.mass.size();
  if (r.exists("atoms/id")) {
    d.id = r.read<std::int64_t>("atoms/id");
  } else {
    d.id.resize(N);
    for (std::size_t k = 0; k < N; ++k) d.id[k] = static_cast<std::int64_t>(k) + 1;
  }
  d.species = r.read<std::int32_t>("atoms/species");
  d.mean = r.read<double>("atoms/mean_position");
  d.covariance = r.read<double>("atoms/covariance");
  if (r.exists("atoms/stderr_position")) d.stderr_mean = r.read<double>("atoms/stderr_position");
  if (d.id.size() != N || d.species.size() != N || d.mean.size() != 3 * N || d.covariance.size() != 9 * N ||
      (!d.stderr_mean.empty() && d.stderr_mean.size() != 3 * N))
    throw Error(r.where("atoms") + ": per-atom datasets do not match the atom count (" + std::to_string(N) +
                " masses)");
  check_atoms(r, d);
  return d;
}

}  // namespace cg::density
