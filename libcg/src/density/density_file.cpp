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
  d.units = r.read_string("parameters/units");
  d.potential = r.read_string("parameters/potential");
  d.frames_used = r.read_scalar<std::int64_t>("parameters/frames_used");
  const auto e = r.read<double>("box/edges");
  const auto o = r.read<double>("box/offset");
  const auto p = r.read<std::uint8_t>("box/periodic");
  if (e.size() != 9 || o.size() != 3 || p.size() != 3) throw Error(r.where("box") + ": malformed box");
  Eigen::Matrix3d h;
  for (int row = 0; row < 3; ++row)
    for (int c = 0; c < 3; ++c) h(c, row) = e[3 * row + c];
  d.box = Box::from_h(h, {o[0], o[1], o[2]});
  d.box.periodic = {p[0] != 0, p[1] != 0, p[2] != 0};
  d.id = r.read<std::int64_t>("atoms/id");
  d.species = r.read<std::int32_t>("atoms/species");
  d.mass = r.read<double>("atoms/mass");
  d.mean = r.read<double>("atoms/mean_position");
  d.covariance = r.read<double>("atoms/covariance");
  d.stderr_mean = r.read<double>("atoms/stderr_position");
  const std::size_t N = d.id.size();
  if (d.species.size() != N || d.mass.size() != N || d.mean.size() != 3 * N || d.covariance.size() != 9 * N)
    throw Error(r.where("atoms") + ": per-atom datasets do not match the atom count");
  return d;
}

}  // namespace cg::density
