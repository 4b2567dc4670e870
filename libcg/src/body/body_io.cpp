#include "cg/body/body_io.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "cg/core/error.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/potential/potential.hpp"

namespace cg::body {

namespace {
std::string power(const UnitSystem& u, const std::string& base, int p) {
  if (u.is_lj()) return "";
  const std::string L = u.unit(Dim::length);
  if (p == 0) return base;
  return (base.empty() ? "" : base + " ") + L + std::to_string(p);
}

// body.h5 box (the layout cg-pd reads): lo[3], edges[3] = (lx, ly, lz), tilt[3] = (xy, xz, yz),
// periodic[3].
void write_box(const h5::Group& g, const Box& box, const UnitSystem& u) {
  g.write("lo", std::vector<double>(box.lo.begin(), box.lo.end()), {3}, u.unit(Dim::length));
  g.write("edges", std::vector<double>(box.len.begin(), box.len.end()), {3}, u.unit(Dim::length));
  g.write("tilt", std::vector<double>{box.xy, box.xz, box.yz}, {3}, u.unit(Dim::length));
  g.write("periodic", std::vector<std::int32_t>{box.periodic[0], box.periodic[1], box.periodic[2]}, {3});
}

Box read_body_box(const h5::Group& g) {
  const auto lo = g.read<double>("lo"), e = g.read<double>("edges"), t = g.read<double>("tilt");
  const auto p = g.read<std::int32_t>("periodic");
  if (lo.size() != 3 || e.size() != 3 || t.size() != 3 || p.size() != 3) throw Error(g.where() + ": malformed box");
  Box b;
  b.lo = {lo[0], lo[1], lo[2]};
  b.len = {e[0], e[1], e[2]};
  b.xy = t[0];
  b.xz = t[1];
  b.yz = t[2];
  b.periodic = {p[0] != 0, p[1] != 0, p[2] != 0};
  return b;
}

// density.h5 box: edges[3,3] rows a, b, c; offset[3]; periodic[3].
Box read_box(const h5::Group& g) {
  const auto e = g.read<double>("edges");
  const auto o = g.read<double>("offset");
  const auto p = g.read<std::int32_t>("periodic");
  if (e.size() != 9 || o.size() != 3 || p.size() != 3) throw Error(g.where() + ": malformed box");
  Eigen::Matrix3d H;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) H(c, r) = e[3 * r + c];
  if (std::abs(H(1, 0)) + std::abs(H(2, 0)) + std::abs(H(2, 1)) > 1e-12 * H.norm())
    throw Error(g.where("edges") + ": box vectors must be LAMMPS' upper-triangular form");
  Box b = Box::from_h(H, {o[0], o[1], o[2]});
  b.periodic = {p[0] != 0, p[1] != 0, p[2] != 0};
  return b;
}

template <class T>
std::vector<T> need(const h5::Group& g, const std::string& name, std::size_t n, const char* what) {
  std::vector<T> v = g.read<T>(name);
  if (v.size() != n)
    throw Error(g.where(name) + ": has " + std::to_string(v.size()) + " values, expected " + std::to_string(n) + " (" +
                what + ")");
  return v;
}
}  // namespace

void write_body(const std::filesystem::path& path, const Body& b, const io::Provenance& prov) {
  const UnitSystem& u = units(b.units);
  const int d = b.dimension;
  const std::string E = u.unit(Dim::energy);
  h5::File f = h5::File::create(path);
  const h5::Group& r = f.root();
  r.set_attr("schema_version", static_cast<std::int64_t>(kBodySchemaVersion));
  r.set_attr("format", std::string("cg-body"));
  r.set_attr("kind", b.kind);
  r.set_attr("units", b.units);
  r.set_attr("dimension", static_cast<std::int64_t>(d));
  r.set_attr("horizon", b.horizon);
  r.set_attr("horizon_unit", u.unit(Dim::length));
  r.set_attr("temperature", b.temperature);
  r.set_attr("embedded", static_cast<std::int64_t>(b.embedded ? 1 : 0));
  r.set_attr("node_spacing", b.node_spacing);
  r.set_attr("grid_shape", std::vector<std::int64_t>{b.grid_shape[0], b.grid_shape[1], b.grid_shape[2]});
  r.set_attr("grid_spacing", std::vector<double>{b.grid_spacing[0], b.grid_spacing[1], b.grid_spacing[2]});
  r.set_attr("history", b.history.empty() ? std::vector<std::string>{""} : b.history);
  r.write_string("potential", b.potential);
  r.write_strings("history", b.history);
  write_box(r.create("box"), b.box, u);

  const std::size_t N = b.nodes(), nnz = b.nbonds(), nf = b.family.size();
  const auto n = static_cast<hsize_t>(N);
  const auto m = static_cast<hsize_t>(nnz);
  const h5::Group g = r.create("nodes");
  g.write("x", b.x, {n, 3}, u.unit(Dim::length));
  g.write("volume", b.volume, {n}, power(u, "", d));
  g.write("mass", b.mass, {n}, u.unit(Dim::mass));
  std::vector<double> rho(N);
  for (std::size_t i = 0; i < N; ++i) rho[i] = b.mass[i] / b.volume[i];
  g.write("density", rho, {n}, power(u, u.unit(Dim::mass), -d));
  g.write("type", b.species.empty() ? std::vector<std::int32_t>(N, 1) : b.species, {n});
  if (b.node_spacing > 0) g.set_attr("lattice_spacing", b.node_spacing);
  if (!b.embedding.empty()) g.write("embedding_energy", b.embedding, {n}, E);

  const h5::Group bo = r.create("bonds");
  bo.write("offsets", b.offsets, {n + 1});
  bo.write("partners", b.partner, {m});
  bo.write("xi", b.zeta, {m, 3}, u.unit(Dim::length));
  bo.write("force0", b.f0, {m, 3}, power(u, E, -(2 * d + 1)));
  bo.write("micromodulus_tensor", b.C, {m, 3, 3}, power(u, E, -(2 * d + 2)));
  // Scalar per unit stretch (what a PMB-type engine uses): c = |xi| e^T C e, f = c s along the bond.
  std::vector<double> cs(nnz);
  for (std::size_t k = 0; k < nnz; ++k) {
    const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * k]);
    cs[k] = z.dot(C * z) / z.norm();
  }
  bo.write("micromodulus", cs, {m}, power(u, E, -(2 * d + 1)));
  bo.write("family_bond", b.family_of_bond, {m});

  // Nonlinear force tables (the form cg-pd reads): bond k of an exact-position (T = 0) pair body
  // uses table family[k]: force density f(s) [E/L^(2d+1)] along the deformed bond versus
  // stretch s = |y|/|xi| - 1, f = c/V_J dPhi/dr at r = |xi| (1 + s). Bonds with equal species,
  // scale, |xi| and weight share a table; written only when every bond has one and there are at
  // most kMaxTables tables (an irregular T = 0 configuration would need one per bond).
  if (!b.embedded && nnz > 0) {
    constexpr std::size_t kMaxTables = 4096;
    constexpr int np = 256;
    auto pot = potential::make_potential_from_toml(b.potential, "body potential");
    std::map<std::tuple<int, int, double, long long, long long>, int> tid;
    struct Key {
      int ti, tj;
      double scale, length, weight;
    };
    std::vector<Key> keys;
    std::vector<std::int32_t> family(nnz, -1);
    bool all = true;
    for (std::size_t k = 0; k < nnz && all; ++k) {
      const auto fi = b.family_of_bond[k];
      if (fi < 0) {
        all = false;
        break;
      }
      const FamilyBond& fb = b.family[static_cast<std::size_t>(fi)];
      for (double c : fb.cov) all = all && c == 0;
      const double len = fb.xi.norm(), w = fb.weight / b.volume[static_cast<std::size_t>(b.partner[k])];
      const auto key = std::make_tuple(fb.ti, fb.tj, fb.scale, std::llround(len * 1e9 / b.horizon), std::llround(std::log(w) * 1e9));
      auto it = tid.find(key);
      if (it == tid.end()) {
        it = tid.emplace(key, static_cast<int>(keys.size())).first;
        keys.push_back({fb.ti, fb.tj, fb.scale, len, w});
      }
      family[k] = it->second;
      if (keys.size() > kMaxTables) all = false;
    }
    if (all) {
      const std::size_t F = keys.size();
      std::vector<double> st(F * np), fo(F * np);
      for (std::size_t t = 0; t < F; ++t) {
        const Key& kk = keys[t];
        const double smax = std::max(0.5, 1.25 * b.horizon / kk.length - 1);
        for (int i = 0; i < np; ++i) {
          const double sv = -0.3 + (smax + 0.3) * i / (np - 1);
          st[t * np + static_cast<std::size_t>(i)] = sv;
          fo[t * np + static_cast<std::size_t>(i)] =
              kk.weight * kk.scale * pot->pair(kk.ti, kk.tj, kk.scale * kk.length * (1 + sv)).d1;
        }
      }
      bo.write("family", family, {m});
      const h5::Group tg = bo.create("tables");
      tg.write("stretch", st, {static_cast<hsize_t>(F), static_cast<hsize_t>(np)});
      tg.write("force", fo, {static_cast<hsize_t>(F), static_cast<hsize_t>(np)}, power(u, E, -(2 * d + 1)));
    }
  }

  const h5::Group fa = r.create("family");
  std::vector<double> xi(3 * nf), cov(6 * nf), w(nf), s(nf);
  std::vector<std::int32_t> sp(2 * nf), pa(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    const FamilyBond& fb = b.family[k];
    for (int c = 0; c < 3; ++c) xi[3 * k + c] = fb.xi[c];
    for (int c = 0; c < 6; ++c) cov[6 * k + c] = fb.cov[c];
    w[k] = fb.weight;
    s[k] = fb.scale;
    sp[2 * k] = fb.ti;
    sp[2 * k + 1] = fb.tj;
    pa[k] = fb.partner;
  }
  const auto q = static_cast<hsize_t>(nf);
  fa.write("offsets", b.family_offsets, {n + 1});
  fa.write("xi", xi, {q, 3}, u.unit(Dim::length));
  fa.write("covariance", cov, {q, 6}, power(u, "", 2));
  fa.write("weight", w, {q}, power(u, "", -d));
  fa.write("scale", s, {q});
  fa.write("species", sp, {q, 2});
  fa.write("partner", pa, {q});
  io::write_provenance(r, prov);
  f.close();
}

Body read_body(const std::filesystem::path& path) {
  const std::string p = path.string();
  if (!std::filesystem::exists(path)) throw Error(p + ": no such file");
  if (!h5::is_hdf5(path)) throw Error(p + ": not an HDF5 file");
  h5::File f = h5::File::open_read(path);
  const h5::Group& r = f.root();
  if (!r.has_attr("schema_version") || !r.has_attr("format") || r.attr_string("format") != "cg-body")
    throw Error(p + ": not a body.h5 file (no format = cg-body / schema_version attribute)");
  const auto ver = r.attr_int("schema_version");
  if (ver != kBodySchemaVersion)
    throw Error(p + ": body schema_version " + std::to_string(ver) + " is not supported (this build reads " +
                std::to_string(kBodySchemaVersion) + ")");
  Body b;
  b.kind = r.attr_string("kind");
  b.units = r.attr_string("units");
  if (!is_unit_style(b.units)) throw Error(p + ":/@units: unknown unit style '" + b.units + "'");
  b.dimension = static_cast<int>(r.attr_int("dimension"));
  b.horizon = r.attr_double("horizon");
  b.temperature = r.attr_double("temperature");
  b.embedded = r.attr_int("embedded") != 0;
  b.node_spacing = r.attr_double("node_spacing");
  {
    const auto gs = r.attr_ints("grid_shape");
    const auto gh = r.attr_doubles("grid_spacing");
    if (gs.size() != 3 || gh.size() != 3) throw Error(p + ":/@grid_shape, grid_spacing: need 3 values each");
    for (int d = 0; d < 3; ++d) {
      b.grid_shape[d] = static_cast<int>(gs[d]);
      b.grid_spacing[d] = gh[d];
    }
  }
  b.potential = r.read_string("potential");
  b.history = r.read_strings("history");
  b.box = read_body_box(r.open("box"));
  const h5::Group g = r.open("nodes");
  b.volume = g.read<double>("volume");
  const std::size_t N = b.volume.size();
  b.x = need<double>(g, "x", 3 * N, "3 per node");
  b.mass = need<double>(g, "mass", N, "one per node");
  if (b.kind == "atomistic") b.species = need<std::int32_t>(g, "type", N, "one per node");
  if (g.exists("embedding_energy")) b.embedding = need<double>(g, "embedding_energy", N, "one per node");
  const h5::Group bo = r.open("bonds");
  b.offsets = need<std::int64_t>(bo, "offsets", N + 1, "N+1 CSR offsets");
  const auto nnz = static_cast<std::size_t>(b.offsets.back());
  b.partner = need<std::int32_t>(bo, "partners", nnz, "offsets[N]");
  b.zeta = need<double>(bo, "xi", 3 * nnz, "3 per bond");
  b.f0 = need<double>(bo, "force0", 3 * nnz, "3 per bond");
  b.C = need<double>(bo, "micromodulus_tensor", 9 * nnz, "9 per bond");
  b.family_of_bond = need<std::int64_t>(bo, "family_bond", nnz, "one per bond");
  const h5::Group fa = r.open("family");
  b.family_offsets = need<std::int64_t>(fa, "offsets", N + 1, "N+1 CSR offsets");
  const auto nf = static_cast<std::size_t>(b.family_offsets.back());
  const auto xi = need<double>(fa, "xi", 3 * nf, "3 per family bond");
  const auto cov = need<double>(fa, "covariance", 6 * nf, "6 per family bond");
  const auto w = need<double>(fa, "weight", nf, "one per family bond");
  const auto s = need<double>(fa, "scale", nf, "one per family bond");
  const auto sp = need<std::int32_t>(fa, "species", 2 * nf, "2 per family bond");
  const auto pa = need<std::int32_t>(fa, "partner", nf, "one per family bond");
  b.family.resize(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    FamilyBond& fb = b.family[k];
    fb.xi = Eigen::Vector3d(xi[3 * k], xi[3 * k + 1], xi[3 * k + 2]);
    for (int c = 0; c < 6; ++c) fb.cov[c] = cov[6 * k + c];
    fb.weight = w[k];
    fb.scale = s[k];
    fb.ti = sp[2 * k];
    fb.tj = sp[2 * k + 1];
    fb.partner = pa[k];
  }
  for (std::size_t i = 0; i < N; ++i)
    if (b.offsets[i + 1] < b.offsets[i] || b.family_offsets[i + 1] < b.family_offsets[i])
      throw Error(p + ": CSR offsets are not monotone at node " + std::to_string(i));
  for (const auto j : b.partner)
    if (j < 0 || static_cast<std::size_t>(j) >= N) throw Error(p + ":/bonds/partners: partner out of range");
  return b;
}

AtomSet read_atom_set_density(const std::filesystem::path& path) {
  // Layout: the density branch's docs/schemas/density.md (schema_version 1).
  const std::string p = path.string();
  h5::File f = h5::File::open_read(path);
  const h5::Group& r = f.root();
  if (!r.has_attr("schema_version"))
    throw Error(p + ": neither an H5MD trajectory nor a density.h5 file (no schema_version attribute)");
  if (r.attr_int("schema_version") != 1)
    throw Error(p + ": density.h5 schema_version " + std::to_string(r.attr_int("schema_version")) +
                " is not supported (this build reads 1)");
  AtomSet a;
  a.source = p;
  if (!r.exists("atoms")) throw Error(p + ": no /atoms group (per-atom statistics)");
  const h5::Group at = r.open("atoms");
  a.mass = at.read<double>("mass");
  const std::size_t N = a.mass.size();
  if (!at.exists("mean_position") && at.has_attr("statistics") && at.attr_string("statistics") == "none")
    throw Error(p + ": written by cg-density with statistics.per_atom = false (fields only, no per-atom statistics to build a body from)");
  a.mean = need<double>(at, "mean_position", 3 * N, "[N,3] mean positions");
  a.covariance = need<double>(at, "covariance", 9 * N, "[N,3,3] covariances");
  a.species = need<std::int32_t>(at, "species", N, "one per atom");
  a.box = read_box(r.open("box"));
  const h5::Group par = r.open("parameters");
  a.units = par.read_string("units");
  if (par.exists("potential")) a.potential = par.read_string("potential");
  if (par.exists("dimension")) a.dimension = static_cast<int>(par.read_scalar<std::int64_t>("dimension"));
  if (par.exists("temperature")) a.temperature = par.read_scalar<double>("temperature");
  return a;
}

AtomSet read_atom_set_trajectory(const std::filesystem::path& path, long frame) {
  io::H5mdReader rd(path);
  const auto& m = rd.meta();
  if (rd.frames() == 0) throw Error(path.string() + ": trajectory has no frames");
  const long nf = static_cast<long>(rd.frames());
  const long i = frame < 0 ? nf + frame : frame;
  if (i < 0 || i >= nf)
    throw UsageError("frame: " + std::to_string(frame) + " is outside the trajectory's " + std::to_string(nf) + " frames");
  const Frame fr = rd.frame(static_cast<std::size_t>(i));
  AtomSet a;
  a.source = path.string();
  a.units = m.units;
  a.dimension = m.dimension;
  a.box = fr.box;
  a.mass = m.mass;
  a.species = m.species;
  a.potential = m.potential;
  a.covariance.assign(9 * m.natoms(), 0.0);
  a.mean.resize(3 * m.natoms());
  for (std::size_t k = 0; k < m.natoms(); ++k) {
    const Eigen::Vector3d x = fr.unwrapped(k);
    for (int c = 0; c < 3; ++c) a.mean[3 * k + c] = x[c];
  }
  if (a.potential.empty())
    throw Error(path.string() + ": the trajectory records no potential (/parameters/potential); cg-body needs it");
  return a;
}

AtomSet read_atom_set(const std::filesystem::path& path, long frame) {
  const std::string p = path.string();
  if (!std::filesystem::exists(path)) throw Error(p + ": no such file");
  if (!h5::is_hdf5(path)) throw Error(p + ": not an HDF5 file");
  bool h5md = false;
  {
    h5::File f = h5::File::open_read(path);
    h5md = f.root().exists("h5md");
  }
  return h5md ? read_atom_set_trajectory(path, frame) : read_atom_set_density(path);
}

}  // namespace cg::body
