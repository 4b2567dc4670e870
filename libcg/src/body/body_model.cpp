// The Body data model's own operations: checks, node spacing, node reordering.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <unordered_set>

#include "cg/body/body.hpp"
#include "cg/core/error.hpp"
#include "cg/core/units.hpp"

namespace cg::body {

double Body::spacing() const {
  if (lattice_spacing > 0) return lattice_spacing;
  if (node_spacing > 0) return node_spacing;
  if (volume.empty()) return 0;
  const double mean = total_volume() / static_cast<double>(volume.size());
  return std::pow(mean, 1.0 / std::clamp(dimension, 1, 3));
}

namespace {

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

void check_csr(const std::string& where, const std::string& what, const std::vector<std::int64_t>& off, std::size_t n,
               std::size_t entries) {
  if (off.size() != n + 1)
    throw Error(where + ": " + what + " offsets have " + std::to_string(off.size()) + " values, expected " +
                std::to_string(n + 1));
  if (off.front() != 0 || off.back() != static_cast<std::int64_t>(entries))
    throw Error(where + ": " + what + " offsets must start at 0 and end at " + std::to_string(entries));
  for (std::size_t i = 0; i < n; ++i)
    if (off[i + 1] < off[i]) throw Error(where + ": " + what + " offsets decrease at node " + std::to_string(i));
}

void check_finite(const std::string& where, const std::string& what, const std::vector<double>& v, std::size_t per) {
  for (std::size_t k = 0; k < v.size(); ++k)
    if (!std::isfinite(v[k]))
      throw Error(where + ": " + what + " of entry " + std::to_string(k / per) + " is not finite (" + num(v[k]) + ")");
}

void validate_nodes(const Body& b, const std::string& where) {
  const std::size_t n = b.nodes();
  if (n == 0) throw Error(where + ": the body has no nodes");
  auto sized = [&](std::size_t have, std::size_t per, const char* what) {
    if (have != per * n)
      throw Error(where + ": " + what + " has " + std::to_string(have) + " values for " + std::to_string(n) + " nodes");
  };
  sized(b.x.size(), 3, "node positions");
  sized(b.mass.size(), 1, "node masses");
  if (!b.species.empty()) sized(b.species.size(), 1, "node types");
  if (!b.id.empty()) sized(b.id.size(), 1, "node ids");
  if (!b.velocity.empty()) sized(b.velocity.size(), 3, "node velocities");
  if (!b.no_fail.empty()) sized(b.no_fail.size(), 1, "no_fail flags");
  if (!b.embedding.empty()) sized(b.embedding.size(), 1, "embedding energies");
  std::unordered_set<std::int64_t> seen;
  seen.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string node = "node id " + std::to_string(b.node_id(i));
    for (int d = 0; d < 3; ++d) {
      const double x = b.x[3 * i + static_cast<std::size_t>(d)];
      if (!std::isfinite(x)) throw Error(where + ": " + node + ": position is not finite (" + num(x) + ")");
      if (!b.velocity.empty() && !std::isfinite(b.velocity[3 * i + static_cast<std::size_t>(d)]))
        throw Error(where + ": " + node + ": velocity is not finite (" +
                    num(b.velocity[3 * i + static_cast<std::size_t>(d)]) + ")");
    }
    if (!(b.volume[i] > 0) || !std::isfinite(b.volume[i]))
      throw Error(where + ": " + node + ": volume must be positive and finite (got " + num(b.volume[i]) + ")");
    if (!(b.mass[i] > 0) || !std::isfinite(b.mass[i]))
      throw Error(where + ": " + node + ": mass must be positive and finite (got " + num(b.mass[i]) + ")");
    if (!b.species.empty() && b.species[i] < 1)
      throw Error(where + ": " + node + ": type must be >= 1 (got " + std::to_string(b.species[i]) + ")");
    if (!seen.insert(b.node_id(i)).second) throw Error(where + ": " + node + ": duplicate node id");
  }
}

}  // namespace

namespace {
// The state term: finite, a 3D body with bonds, N with the major symmetry (to round-off).
void validate_state(const Body& b, const std::string& where) {
  if (!b.state_modulus.allFinite() || !b.state_stress.allFinite())
    throw Error(where + ": /state: modulus or stress is not finite");
  if (b.dimension != 3 || !b.has_bonds()) throw Error(where + ": /state: a state term needs a 3D body with bonds");
  const double scale = b.state_modulus.cwiseAbs().maxCoeff();
  if ((b.state_modulus - b.state_modulus.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    throw Error(where + ": /state/modulus: not symmetric (N_ijkl must equal N_klij)");
}
}  // namespace

void validate(const Body& b, const std::string& where) {
  if (b.dimension < 1 || b.dimension > 3)
    throw Error(where + ": dimension must be 1, 2 or 3 (got " + std::to_string(b.dimension) + ")");
  if (!is_unit_style(b.units)) throw Error(where + ": unknown unit style '" + b.units + "'");
  validate_nodes(b, where);
  const std::size_t n = b.nodes();
  if (!(b.lattice_spacing >= 0) || !std::isfinite(b.lattice_spacing))
    throw Error(where + ": lattice spacing must be finite and >= 0 (got " + num(b.lattice_spacing) + ")");
  for (std::size_t d = 0; d < 3; ++d)
    if (!std::isfinite(b.box.lo[d]) || !(b.box.len[d] > 0) || !std::isfinite(b.box.len[d]))
      throw Error(where + ": box " + "xyz"[d] + " extent must be positive and finite (lo " + num(b.box.lo[d]) +
                  ", length " + num(b.box.len[d]) + ")");
  if (b.has_bonds()) {
    check_csr(where, "bond", b.offsets, n, b.partner.size());
    const std::size_t nnz = b.nbonds();
    for (std::size_t k = 0; k < nnz; ++k)
      if (b.partner[k] < 0 || static_cast<std::size_t>(b.partner[k]) >= n)
        throw Error(where + ": bond " + std::to_string(k) + ": partner " + std::to_string(b.partner[k]) +
                    " is not a node (0.." + std::to_string(n - 1) + ")");
    if (b.zeta.size() != 3 * nnz || b.f0.size() != 3 * nnz || b.C.size() != 9 * nnz || b.family_of_bond.size() != nnz)
      throw Error(where + ": bond arrays (xi, force0, micromodulus_tensor, family_bond) do not have " +
                  std::to_string(nnz) + " entries");
    check_finite(where, "bond vector xi", b.zeta, 3);
    check_finite(where, "bond force0", b.f0, 3);
    check_finite(where, "bond micromodulus tensor", b.C, 9);
    for (std::size_t k = 0; k < nnz; ++k)
      if (b.family_of_bond[k] < -1 || b.family_of_bond[k] >= static_cast<std::int64_t>(b.family.size()))
        throw Error(where + ": bond " + std::to_string(k) + ": family bond index " +
                    std::to_string(b.family_of_bond[k]) + " out of range");
  }
  if (b.state) validate_state(b, where);
  if (!b.family_offsets.empty() || !b.family.empty()) {
    check_csr(where, "family", b.family_offsets, n, b.family.size());
    for (std::size_t k = 0; k < b.family.size(); ++k) {
      const FamilyBond& f = b.family[k];
      bool ok = f.xi.allFinite() && std::isfinite(f.weight) && std::isfinite(f.scale) && f.scale > 0;
      for (double c : f.cov) ok = ok && std::isfinite(c);
      if (!ok)
        throw Error(where + ": family bond " + std::to_string(k) +
                    ": vector, covariance, weight or scale is not finite");
      if (f.partner < -1 || f.partner >= static_cast<std::int32_t>(n))
        throw Error(where + ": family bond " + std::to_string(k) + ": partner " + std::to_string(f.partner) +
                    " out of range");
      if (f.ti < 1 || f.tj < 1)
        throw Error(where + ": family bond " + std::to_string(k) + ": species " + std::to_string(f.ti) + ", " +
                    std::to_string(f.tj) + " are not LAMMPS types (>= 1)");
    }
  }
}

namespace {
// Rows of a CSR structure in the new node order; `row(k_new, k_old_entry, k_new_entry)` moves
// one entry.
template <class Move>
std::vector<std::int64_t> permute_csr(const std::vector<std::int64_t>& off, const std::vector<std::size_t>& perm,
                                      Move&& move) {
  const std::size_t n = perm.size();
  std::vector<std::int64_t> o(n + 1, 0);
  for (std::size_t k = 0; k < n; ++k) o[k + 1] = o[k] + (off[perm[k] + 1] - off[perm[k]]);
  for (std::size_t k = 0; k < n; ++k)
    for (std::int64_t e = off[perm[k]], t = o[k]; e < off[perm[k] + 1]; ++e, ++t)
      move(static_cast<std::size_t>(e), static_cast<std::size_t>(t));
  return o;
}

template <class T>
void gather(std::vector<T>& v, const std::vector<std::size_t>& perm, std::size_t w) {
  if (v.empty()) return;
  std::vector<T> out;
  out.reserve(v.size());
  for (std::size_t k = 0; k < perm.size(); ++k)
    for (std::size_t c = 0; c < w; ++c) out.push_back(v[w * perm[k] + c]);
  v.swap(out);
}
}  // namespace

void permute_nodes(Body& b, const std::vector<std::size_t>& perm) {
  const std::size_t n = b.nodes();
  if (perm.size() != n)
    throw Error("permute_nodes: " + std::to_string(perm.size()) + " indices for " + std::to_string(n) + " nodes");
  std::vector<std::size_t> inv(n, n);
  for (std::size_t k = 0; k < n; ++k) {
    if (perm[k] >= n || inv[perm[k]] != n) throw Error("permute_nodes: not a permutation");
    inv[perm[k]] = k;
  }
  gather(b.x, perm, 3);
  gather(b.volume, perm, 1);
  gather(b.mass, perm, 1);
  gather(b.species, perm, 1);
  gather(b.embedding, perm, 1);
  gather(b.id, perm, 1);
  gather(b.velocity, perm, 3);
  gather(b.no_fail, perm, 1);
  const auto renum = [&](std::int32_t j) {
    return j < 0 ? j : static_cast<std::int32_t>(inv[static_cast<std::size_t>(j)]);
  };
  // Family first: bonds refer to family entries by index.
  std::vector<std::int64_t> fam_new(b.family.size(), -1);
  if (!b.family_offsets.empty()) {
    std::vector<FamilyBond> fam(b.family.size());
    b.family_offsets = permute_csr(b.family_offsets, perm, [&](std::size_t e, std::size_t t) {
      fam[t] = b.family[e];
      fam[t].partner = renum(fam[t].partner);
      fam_new[e] = static_cast<std::int64_t>(t);
    });
    b.family = std::move(fam);
  }
  if (b.has_bonds()) {
    const std::size_t nnz = b.nbonds();
    std::vector<std::int32_t> partner(nnz);
    std::vector<double> zeta(3 * nnz), f0(3 * nnz), C(9 * nnz);
    std::vector<std::int64_t> fob(nnz);
    b.offsets = permute_csr(b.offsets, perm, [&](std::size_t e, std::size_t t) {
      partner[t] = renum(b.partner[e]);
      std::copy_n(&b.zeta[3 * e], 3, &zeta[3 * t]);
      std::copy_n(&b.f0[3 * e], 3, &f0[3 * t]);
      std::copy_n(&b.C[9 * e], 9, &C[9 * t]);
      const std::int64_t f = b.family_of_bond[e];
      fob[t] = f < 0 ? f : fam_new[static_cast<std::size_t>(f)];
    });
    b.partner = std::move(partner);
    b.zeta = std::move(zeta);
    b.f0 = std::move(f0);
    b.C = std::move(C);
    b.family_of_bond = std::move(fob);
  }
}

}  // namespace cg::body
