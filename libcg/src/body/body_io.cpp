#include "cg/body/body_io.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <tuple>

#include "cg/core/error.hpp"
#include "cg/density/density_file.hpp"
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
  b.check(g.where());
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

// Nonlinear force tables: bond k of an exact-position (T = 0) pair body uses table family[k]:
// force density f(s) [E/L^(2d+1)] along the deformed bond versus stretch s = |y|/|xi| - 1,
// f = c/V_J dPhi/dr at r = |xi| (1 + s). Bonds with equal species, scale, |xi| and weight share
// a table; none when a bond has no full family bond or thermal covariance, or when there would be
// more than kMaxTables tables (an irregular T = 0 configuration would need one per bond).
BondTables bond_force_tables(const Body& b) {
  BondTables out;
  const std::size_t nnz = b.nbonds();
  if (b.embedded || nnz == 0 || b.potential.empty()) return out;
  constexpr std::size_t kMaxTables = 4096;
  constexpr int np = 256;
  std::map<std::tuple<int, int, double, long long, long long>, int> tid;
  struct Key {
    int ti, tj;
    double scale, length, weight;
  };
  std::vector<Key> keys;
  std::vector<std::int32_t> family(nnz, -1);
  for (std::size_t k = 0; k < nnz; ++k) {
    const auto fi = b.family_of_bond[k];
    if (fi < 0) return out;
    const FamilyBond& fb = b.family[static_cast<std::size_t>(fi)];
    for (double c : fb.cov)
      if (c != 0) return out;
    const double len = fb.xi.norm(), w = fb.weight / b.volume[static_cast<std::size_t>(b.partner[k])];
    const auto key =
        std::make_tuple(fb.ti, fb.tj, fb.scale, std::llround(len * 1e9 / b.horizon), std::llround(std::log(w) * 1e9));
    auto it = tid.find(key);
    if (it == tid.end()) {
      it = tid.emplace(key, static_cast<int>(keys.size())).first;
      keys.push_back({fb.ti, fb.tj, fb.scale, len, w});
    }
    family[k] = it->second;
    if (keys.size() > kMaxTables) return out;
  }
  auto pot = potential::make_potential_from_toml(b.potential, "body potential");
  const std::size_t F = keys.size();
  out.tables = F;
  out.samples = np;
  out.stretch.resize(F * np);
  out.force.resize(F * np);
  for (std::size_t t = 0; t < F; ++t) {
    const Key& kk = keys[t];
    const double smax = std::max(0.5, 1.25 * b.horizon / kk.length - 1);
    for (int i = 0; i < np; ++i) {
      const double sv = -0.3 + (smax + 0.3) * i / (np - 1);
      out.stretch[t * np + static_cast<std::size_t>(i)] = sv;
      out.force[t * np + static_cast<std::size_t>(i)] =
          kk.weight * kk.scale * pot->pair(kk.ti, kk.tj, kk.scale * kk.length * (1 + sv)).d1;
    }
  }
  out.family = std::move(family);
  return out;
}

namespace {

void write_nodes(const h5::Group& r, const Body& b, const UnitSystem& u) {
  const int d = b.dimension;
  const std::size_t N = b.nodes();
  const auto n = static_cast<hsize_t>(N);
  const h5::Group g = r.create("nodes");
  g.write("x", b.x, {n, 3}, u.unit(Dim::length));
  g.write("volume", b.volume, {n}, power(u, "", d));
  g.write("mass", b.mass, {n}, u.unit(Dim::mass));
  std::vector<double> rho(N);
  for (std::size_t i = 0; i < N; ++i) rho[i] = b.mass[i] / b.volume[i];
  g.write("density", rho, {n}, power(u, u.unit(Dim::mass), -d));
  g.write("type", b.species.empty() ? std::vector<std::int32_t>(N, 1) : b.species, {n});
  if (b.lattice_spacing > 0)
    g.set_attr("lattice_spacing", b.lattice_spacing);
  else if (b.node_spacing > 0)
    g.set_attr("lattice_spacing", b.node_spacing);
  if (!b.embedding.empty()) g.write("embedding_energy", b.embedding, {n}, u.unit(Dim::energy));
  if (!b.id.empty()) g.write("id", b.id, {n});
  if (!b.velocity.empty()) g.write("velocity", b.velocity, {n, 3}, u.unit(Dim::velocity));
  if (!b.no_fail.empty()) {
    std::vector<std::int32_t> flags(b.no_fail.begin(), b.no_fail.end());
    g.write("no_fail", flags, {n});
  }
}

void write_bonds(const h5::Group& r, const Body& b, const UnitSystem& u) {
  const int d = b.dimension;
  const std::string E = u.unit(Dim::energy);
  const std::size_t nnz = b.nbonds();
  const auto n = static_cast<hsize_t>(b.nodes());
  const auto m = static_cast<hsize_t>(nnz);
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

  const BondTables tab = bond_force_tables(b);
  if (!tab.family.empty()) {
    bo.write("family", tab.family, {m});
    const h5::Group tg = bo.create("tables");
    const auto F = static_cast<hsize_t>(tab.tables), M = static_cast<hsize_t>(tab.samples);
    tg.write("stretch", tab.stretch, {F, M});
    tg.write("force", tab.force, {F, M}, power(u, E, -(2 * d + 1)));
  }
}

void write_family(const h5::Group& r, const Body& b, const UnitSystem& u) {
  const int d = b.dimension;
  const std::size_t nf = b.family.size();
  const auto n = static_cast<hsize_t>(b.nodes());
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
}

// /state (optional): the many-body state term (cg/body/state.hpp), modulus [9,9] (ij, kl) and
// stress [3,3], both [E/L^d].
void write_state(const h5::Group& r, const Body& b, const UnitSystem& u) {
  if (!b.state) return;
  const std::string unit = power(u, u.unit(Dim::energy), -b.dimension);
  const h5::Group g = r.create("state");
  std::vector<double> N(81), S(9);
  for (int a = 0; a < 9; ++a)
    for (int c = 0; c < 9; ++c) N[static_cast<std::size_t>(9 * a + c)] = b.state_modulus(a, c);
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c) S[static_cast<std::size_t>(3 * a + c)] = b.state_stress(a, c);
  g.write("modulus", N, {9, 9}, unit);
  g.write("stress", S, {3, 3}, unit);
}

}  // namespace

void write_body(const std::filesystem::path& path, const Body& b, const io::Provenance& prov) {
  const UnitSystem& u = units(b.units);
  const int d = b.dimension;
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

  write_nodes(r, b, u);
  write_bonds(r, b, u);
  write_family(r, b, u);
  write_state(r, b, u);
  io::write_provenance(r, prov);
  f.close();
}

namespace {
// Optional root attributes of hand-made files take their documented defaults.
template <class Get>
auto attr_or(const h5::Group& r, const std::string& name, Get&& get, decltype(get()) dflt) {
  return r.has_attr(name) ? get() : dflt;
}

void read_nodes(const h5::Group& g, Body& b) {
  std::vector<hsize_t> dims;
  if (!g.exists("x")) throw Error(g.where("x") + ": missing (node reference positions [N,3])");
  b.x = g.read<double>("x", &dims);
  if (dims.size() != 2 || dims[1] != 3) throw Error(g.where("x") + ": expected shape [N,3]");
  const std::size_t N = dims[0];
  if (!g.exists("volume")) throw Error(g.where("volume") + ": missing (node volumes [N])");
  b.volume = need<double>(g, "volume", N, "one per node");
  if (g.exists("mass")) {
    b.mass = need<double>(g, "mass", N, "one per node");
  } else if (g.exists("density")) {
    const auto rho = need<double>(g, "density", N, "one per node");
    b.mass.resize(N);
    for (std::size_t i = 0; i < N; ++i) b.mass[i] = rho[i] * b.volume[i];
  } else {
    throw Error(g.where() + ": needs 'mass' or 'density'");
  }
  if (g.exists("type")) b.species = need<std::int32_t>(g, "type", N, "one per node");
  if (g.exists("id")) b.id = need<std::int64_t>(g, "id", N, "one per node");
  if (g.exists("velocity")) b.velocity = need<double>(g, "velocity", 3 * N, "[N,3]");
  if (g.exists("no_fail")) {
    const auto nf = need<std::int32_t>(g, "no_fail", N, "one per node");
    b.no_fail.resize(N);
    for (std::size_t i = 0; i < N; ++i) b.no_fail[i] = nf[i] != 0 ? 1 : 0;
  }
  if (g.exists("embedding_energy")) b.embedding = need<double>(g, "embedding_energy", N, "one per node");
  if (g.has_attr("lattice_spacing")) b.lattice_spacing = g.attr_double("lattice_spacing");
}

void read_state(const h5::Group& g, Body& b) {
  for (const char* name : {"modulus", "stress"})
    if (!g.exists(name)) throw Error(g.where(name) + ": missing (the state term needs modulus [9,9] and stress [3,3])");
  std::vector<hsize_t> dm, ds;
  const auto N = g.read<double>("modulus", &dm);
  const auto S = g.read<double>("stress", &ds);
  if (dm != std::vector<hsize_t>{9, 9}) throw Error(g.where("modulus") + ": expected shape [9,9]");
  if (ds != std::vector<hsize_t>{3, 3}) throw Error(g.where("stress") + ": expected shape [3,3]");
  b.state = true;
  for (int a = 0; a < 9; ++a)
    for (int c = 0; c < 9; ++c) b.state_modulus(a, c) = N[static_cast<std::size_t>(9 * a + c)];
  for (int a = 0; a < 3; ++a)
    for (int c = 0; c < 3; ++c) b.state_stress(a, c) = S[static_cast<std::size_t>(3 * a + c)];
}

// /bonds: offsets and partners required; xi (default: minimum image of x_J - x_I), force0
// (default 0), micromodulus_tensor (or a scalar micromodulus c: C = c/|xi| e e^T), family_bond
// (default -1) optional.
void read_bonds(const h5::Group& g, Body& b) {
  const std::size_t N = b.nodes();
  b.offsets = need<std::int64_t>(g, "offsets", N + 1, "N+1 CSR offsets");
  if (b.offsets.back() < 0) throw Error(g.where("offsets") + ": negative bond count");
  const auto nnz = static_cast<std::size_t>(b.offsets.back());
  b.partner = need<std::int32_t>(g, "partners", nnz, "offsets[N]");
  for (const auto j : b.partner)
    if (j < 0 || static_cast<std::size_t>(j) >= N)
      throw Error(g.where("partners") + ": partner " + std::to_string(j) + " is not a node (0.." +
                  std::to_string(N - 1) + ")");
  for (std::size_t i = 0; i < N; ++i)
    if (b.offsets[i + 1] < b.offsets[i] || b.offsets[i] < 0)
      throw Error(g.where("offsets") + ": not monotone at node " + std::to_string(i));
  if (g.exists("xi")) {
    b.zeta = need<double>(g, "xi", 3 * nnz, "3 per bond");
  } else {
    b.zeta.resize(3 * nnz);
    for (std::size_t i = 0; i < N; ++i)
      for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
        const auto j = static_cast<std::size_t>(b.partner[k]);
        const Eigen::Vector3d d = b.box.minimum_image(
            Eigen::Vector3d(b.x[3 * j] - b.x[3 * i], b.x[3 * j + 1] - b.x[3 * i + 1], b.x[3 * j + 2] - b.x[3 * i + 2]));
        for (int c = 0; c < 3; ++c) b.zeta[3 * k + static_cast<std::size_t>(c)] = d[c];
      }
  }
  b.f0 = g.exists("force0") ? need<double>(g, "force0", 3 * nnz, "3 per bond") : std::vector<double>(3 * nnz, 0.0);
  if (g.exists("micromodulus_tensor")) {
    b.C = need<double>(g, "micromodulus_tensor", 9 * nnz, "9 per bond");
  } else if (g.exists("micromodulus")) {
    const auto c = need<double>(g, "micromodulus", nnz, "one per bond");
    b.C.assign(9 * nnz, 0.0);
    for (std::size_t k = 0; k < nnz; ++k) {
      const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]);
      const double r = z.norm();
      if (!(r > 0)) throw Error(g.where("xi") + ": bond " + std::to_string(k) + " has zero length");
      const Eigen::Matrix3d Ck = (c[k] / r) * (z / r) * (z / r).transpose();
      for (int a = 0; a < 3; ++a)
        for (int e = 0; e < 3; ++e) b.C[9 * k + static_cast<std::size_t>(3 * a + e)] = Ck(a, e);
    }
  } else {
    throw Error(g.where() + ": needs 'micromodulus_tensor' (or a scalar 'micromodulus')");
  }
  b.family_of_bond = g.exists("family_bond") ? need<std::int64_t>(g, "family_bond", nnz, "one per bond")
                                             : std::vector<std::int64_t>(nnz, -1);
}

void read_family(const h5::Group& fa, Body& b) {
  const std::size_t N = b.nodes();
  b.family_offsets = need<std::int64_t>(fa, "offsets", N + 1, "N+1 CSR offsets");
  if (b.family_offsets.back() < 0) throw Error(fa.where("offsets") + ": negative family size");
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
    for (std::size_t c = 0; c < 6; ++c) fb.cov[c] = cov[6 * k + c];
    fb.weight = w[k];
    fb.scale = s[k];
    fb.ti = sp[2 * k];
    fb.tj = sp[2 * k + 1];
    fb.partner = pa[k];
  }
}

// Bounding box of the nodes (non-periodic) for files without /box.
Box bounding_box(const Body& b) {
  Box box;
  box.periodic = {false, false, false};
  for (std::size_t d = 0; d < 3; ++d) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t i = 0; i < b.nodes(); ++i) {
      lo = std::min(lo, b.x[3 * i + d]);
      hi = std::max(hi, b.x[3 * i + d]);
    }
    box.lo[d] = lo;
    box.len[d] = std::max(hi - lo, b.spacing());
  }
  return box;
}
// Root attributes as they enter: finite, in range, and a grid that matches the nodes.
void check_attributes(const Body& b, const std::string& p) {
  auto nonneg = [&](const char* name, double v) {
    if (!(v >= 0) || !std::isfinite(v))
      throw Error(p + ":/@" + name + ": must be finite and >= 0 (got " + format_value(v) + ")");
  };
  nonneg("horizon", b.horizon);
  nonneg("temperature", b.temperature);
  nonneg("node_spacing", b.node_spacing);
  nonneg("lattice_spacing", b.lattice_spacing);
  std::size_t cells = 1;
  for (std::size_t d = 0; d < 3; ++d) {
    nonneg("grid_spacing", b.grid_spacing[d]);
    if (b.grid_shape[d] < 0) throw Error(p + ":/@grid_shape: negative (" + std::to_string(b.grid_shape[d]) + ")");
    cells *= static_cast<std::size_t>(std::min(b.grid_shape[d], 1 << 30));
  }
  if (b.grid_shape[0] > 0 && cells != b.nodes())
    throw Error(p + ":/@grid_shape: " + std::to_string(b.grid_shape[0]) + " x " + std::to_string(b.grid_shape[1]) +
                " x " + std::to_string(b.grid_shape[2]) + " = " + std::to_string(cells) + " grid points for " +
                std::to_string(b.nodes()) + " nodes");
}
}  // namespace

std::string read_body_units(const std::filesystem::path& path) {
  if (!h5::is_hdf5(path)) throw Error(path.string() + ": not an HDF5 file");
  h5::File f = h5::File::open_read(path);
  if (!f.root().has_attr("units")) throw Error(path.string() + ":/@units: missing (lj, metal, real or si)");
  return f.root().attr_string("units");
}

Body read_body(const std::filesystem::path& path) {
  const std::string p = path.string();
  if (!std::filesystem::exists(path)) throw Error(p + ": no such file");
  if (!h5::is_hdf5(path)) throw Error(p + ": not an HDF5 file");
  h5::File f = h5::File::open_read(path);
  const h5::Group& r = f.root();
  if (!r.has_attr("schema_version") || !r.has_attr("format") || r.attr_string("format") != "cg-body")
    throw Error(p + ": not a body.h5 file (needs the root attributes format = \"cg-body\" and schema_version = " +
                std::to_string(kBodySchemaVersion) + ", docs/schemas/body.md)");
  const auto ver = r.attr_int("schema_version");
  if (ver != kBodySchemaVersion)
    throw Error(p + ": body schema_version " + std::to_string(ver) + " is not supported (this build reads " +
                std::to_string(kBodySchemaVersion) + ")");
  Body b;
  b.source = p;
  if (!r.has_attr("units")) throw Error(p + ":/@units: missing (lj, metal, real or si)");
  b.units = r.attr_string("units");
  if (!is_unit_style(b.units)) throw Error(p + ":/@units: unknown unit style '" + b.units + "'");
  b.kind = attr_or(
      r, "kind", [&] { return r.attr_string("kind"); }, std::string("atomistic"));
  const auto dim = attr_or(
      r, "dimension", [&] { return r.attr_int("dimension"); }, std::int64_t{3});
  if (dim < 1 || dim > 3) throw Error(p + ":/@dimension: must be 1, 2 or 3 (got " + std::to_string(dim) + ")");
  b.dimension = static_cast<int>(dim);
  b.temperature = attr_or(
      r, "temperature", [&] { return r.attr_double("temperature"); }, 0.0);
  b.embedded = attr_or(
                   r, "embedded", [&] { return r.attr_int("embedded"); }, std::int64_t{0}) != 0;
  b.node_spacing = attr_or(
      r, "node_spacing", [&] { return r.attr_double("node_spacing"); }, 0.0);
  if (r.has_attr("grid_shape") || r.has_attr("grid_spacing")) {
    const auto gs = r.attr_ints("grid_shape");
    const auto gh = r.attr_doubles("grid_spacing");
    if (gs.size() != 3 || gh.size() != 3) throw Error(p + ":/@grid_shape, grid_spacing: need 3 values each");
    for (std::size_t d = 0; d < 3; ++d) {
      if (gs[d] < 0 || gs[d] > (1 << 30))
        throw Error(p + ":/@grid_shape: " + std::to_string(gs[d]) + " is outside 0..2^30");
      b.grid_shape[d] = static_cast<int>(gs[d]);
      b.grid_spacing[d] = gh[d];
    }
  }
  if (r.exists("potential")) b.potential = r.read_string("potential");
  if (r.exists("history")) b.history = r.read_strings("history");
  if (!r.exists("nodes")) throw Error(p + ":/nodes: missing (docs/schemas/body.md)");
  read_nodes(r.open("nodes"), b);
  b.box = r.exists("box") ? read_body_box(r.open("box")) : bounding_box(b);
  if (r.exists("bonds")) read_bonds(r.open("bonds"), b);
  if (r.exists("family")) read_family(r.open("family"), b);
  if (r.exists("state")) read_state(r.open("state"), b);
  b.horizon = attr_or(
      r, "horizon", [&] { return r.attr_double("horizon"); }, 0.0);
  if (!r.has_attr("horizon"))
    for (std::size_t k = 0; k < b.nbonds(); ++k)
      b.horizon = std::max(b.horizon, Eigen::Vector3d(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]).norm());
  check_attributes(b, p);
  validate(b, p);
  return b;
}

AtomSet read_atom_set_density(const std::filesystem::path& path) {
  const density::DensityAtoms d = density::read_density_atoms(path);
  AtomSet a;
  a.source = path.string();
  a.units = d.units;
  a.potential = d.potential;
  a.dimension = d.dimension;
  a.temperature = d.temperature;
  a.box = d.box;
  a.mass = d.mass;
  a.species = d.species;
  a.mean = d.mean;
  a.covariance = d.covariance;
  return a;
}

AtomSet read_atom_set_trajectory(const std::filesystem::path& path, long frame) {
  io::H5mdReader rd(path);
  const auto& m = rd.meta();
  if (rd.frames() == 0) throw Error(path.string() + ": trajectory has no frames");
  const long nf = static_cast<long>(rd.frames());
  const long i = frame < 0 ? nf + frame : frame;
  if (i < 0 || i >= nf)
    throw UsageError("frame: " + std::to_string(frame) + " is outside the trajectory's " + std::to_string(nf) +
                     " frames");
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
