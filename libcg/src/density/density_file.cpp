#include "cg/density/density_file.hpp"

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
                ": written by cg-density with statistics.per_atom = false (fields only, no per-atom statistics to build a body from)");
  d.units = r.read_string("parameters/units");
  if (r.exists("parameters/potential")) d.potential = r.read_string("parameters/potential");
  if (r.exists("parameters/dimension")) d.dimension = static_cast<int>(r.read_scalar<std::int64_t>("parameters/dimension"));
  if (r.exists("parameters/temperature")) d.temperature = r.read_scalar<double>("parameters/temperature");
  if (r.exists("parameters/frames_used")) d.frames_used = r.read_scalar<std::int64_t>("parameters/frames_used");
  const auto e = r.read<double>("box/edges");
  const auto o = r.read<double>("box/offset");
  const auto p = r.read<std::uint8_t>("box/periodic");
  if (e.size() != 9 || o.size() != 3 || p.size() != 3) throw Error(r.where("box") + ": malformed box");
  Eigen::Matrix3d h;
  for (int row = 0; row < 3; ++row)
    for (int c = 0; c < 3; ++c) h(c, row) = e[3 * row + c];
  d.box = Box::from_h(h, {o[0], o[1], o[2]});
  d.box.periodic = {p[0] != 0, p[1] != 0, p[2] != 0};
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
    throw Error(r.where("atoms") + ": per-atom datasets do not match the atom count (" + std::to_string(N) + " masses)");
  return d;
}

}  // namespace cg::density
