#include "cg/export/bonded.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/export/micromodulus.hpp"
#include "cg/export/output.hpp"
#include "cg/pd/bonds.hpp"

namespace cg::exporter {
namespace {

using body::Body;

void check_body(const Body& b, const BondedOptions& o) {
  if (!(o.tolerance >= 0 && o.tolerance <= 1e-3)) throw UsageError("tolerance: must be in [0, 1e-3]");
  if (!(o.length_tolerance >= 0 && o.length_tolerance <= 1e-3))
    throw UsageError("length_tolerance: must be in [0, 1e-3]");
  if (!b.has_bonds() || b.nbonds() == 0) throw Error(b.source + ": bonded network: the body has no bonds");
  if (b.box.triclinic())
    throw Error(b.source +
                ": bonded network: triclinic boxes are not exported (cg-pd's central models do not handle them)");
  for (int d = b.dimension; d < 3; ++d)
    for (std::size_t i = 1; i < b.nodes(); ++i)
      if (b.x[3 * i + static_cast<std::size_t>(d)] != b.x[static_cast<std::size_t>(d)])
        throw Error(b.source + ": bonded network: the " + std::to_string(b.dimension) +
                    "D body's nodes differ in their unused " + std::string(1, "xyz"[d]) + " coordinate (node " +
                    std::to_string(b.node_id(i)) + ")");
}

// Clusters of values equal within rel |v_head| + abs in sorted order: for each index of `order`,
// the index (into `order`) of its cluster's first member.
std::vector<std::size_t> clusters(const std::vector<std::size_t>& order, const std::vector<double>& v, double rel,
                                  double abs) {
  std::vector<std::size_t> head(order.size());
  std::size_t h = 0;
  for (std::size_t a = 0; a < order.size(); ++a) {
    if (std::abs(v[order[a]] - v[order[h]]) > rel * std::abs(v[order[h]]) + abs) h = a;
    head[a] = h;
  }
  return head;
}

// Types of items keyed by two values (a first, within the absolute abs_a, then b, within the
// relative rel_b). Returns the 1-based type of each item; `rep` gets each type's representative
// item; change_a, change_b the largest relative change an item's values undergo.
std::vector<std::int32_t> types_of(const std::vector<double>& a, const std::vector<double>& bv, double abs_a,
                                   double rel_b, std::vector<std::size_t>& rep, double& change_a, double& change_b) {
  const std::size_t n = a.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t p, std::size_t q) { return a[p] != a[q] ? a[p] < a[q] : bv[p] < bv[q]; });
  const auto ha = clusters(order, a, 0.0, abs_a);
  auto rel = [](double x, double ref) {
    return ref == 0 ? (x == 0 ? 0.0 : INFINITY) : std::abs(x - ref) / std::abs(ref);
  };
  std::vector<std::int32_t> type(n, 0);
  for (std::size_t s = 0; s < n;) {
    std::size_t z = s;
    while (z < n && ha[z] == ha[s]) ++z;
    std::vector<std::size_t> sub(order.begin() + static_cast<std::ptrdiff_t>(s),
                                 order.begin() + static_cast<std::ptrdiff_t>(z));
    std::stable_sort(sub.begin(), sub.end(), [&](std::size_t p, std::size_t q) { return bv[p] < bv[q]; });
    const auto hb = clusters(sub, bv, rel_b, 0.0);
    for (std::size_t t = 0; t < sub.size(); ++t) {
      if (hb[t] == t) rep.push_back(sub[t]);
      const std::size_t r = rep.back(), item = sub[t];
      type[item] = static_cast<std::int32_t>(rep.size());
      change_a = std::max(change_a, rel(a[item], a[r]));
      change_b = std::max(change_b, rel(bv[item], bv[r]));
    }
    s = z;
  }
  return type;
}

double fmax_abs(double a, double b) { return std::max(std::abs(a), std::abs(b)); }

}  // namespace

BondedNetwork bonded_network(const Body& b, const BondedOptions& opt) {
  check_body(b, opt);
  BondedNetwork net;
  const pd::Bonds bo = pd::bonds_from_body(b, &net.self_image);
  const std::size_t n = b.nodes(), nb = bo.size();
  std::vector<double> K(nb), r0(nb), stiff(n, 0.0);
  net.bi.resize(nb);
  net.bj.resize(nb);
  for (std::size_t i = 0; i < n; ++i)
    for (auto q = static_cast<std::size_t>(bo.offsets[i]); q < static_cast<std::size_t>(bo.offsets[i + 1]); ++q) {
      const auto j = static_cast<std::size_t>(bo.partner[q]);
      const std::int64_t fw = bo.origin[2 * q], rv = bo.origin[2 * q + 1];
      double c = 0;
      if (fw >= 0) c += 0.5 * central_micromodulus(b, static_cast<std::size_t>(fw));
      if (rv >= 0) c += 0.5 * central_micromodulus(b, static_cast<std::size_t>(rv));
      if (fw < 0 || rv < 0) ++net.unmirrored;
      const double* z = fw >= 0 ? &b.zeta[3 * static_cast<std::size_t>(fw)] : &b.zeta[3 * static_cast<std::size_t>(rv)];
      for (std::size_t d = 0; d < 3; ++d)
        if (b.box.periodic[d] && std::abs(z[d]) > 0.45 * b.box.len[d])
          throw Error(b.source + ": bonded network: bond " + std::to_string(b.node_id(i)) + "-" +
                      std::to_string(b.node_id(j)) + " spans " + num(std::abs(z[d])) + " along " + "xyz"[d] +
                      ", more than 0.45 of the periodic box (" + num(b.box.len[d]) +
                      "): LAMMPS bonds join closest images; replicate the body into a larger box");
      r0[q] = bo.length(q);
      K[q] = b.volume[i] * b.volume[j] * c / (2 * r0[q]);
      if (!std::isfinite(K[q]))
        throw Error(b.source + ": bonded network: bond " + std::to_string(b.node_id(i)) + "-" +
                    std::to_string(b.node_id(j)) + " has a non-finite stiffness");
      net.bi[q] = i;
      net.bj[q] = j;
      stiff[i] += c / r0[q] * b.volume[j];
      stiff[j] += c / r0[q] * b.volume[i];
      net.max_r0 = std::max(net.max_r0, r0[q]);
    }
  std::vector<std::size_t> rep;
  // Rest lengths merge within length_tolerance of the largest coordinate: the scale of the
  // round-off of any distance computed from the positions.
  double extent = 0;
  for (const double x : b.x) extent = std::max(extent, std::abs(x));
  net.btype = types_of(r0, K, opt.length_tolerance * extent, opt.tolerance, rep, net.length_change, net.type_change);
  for (const auto r : rep) {
    net.r0.push_back(r0[r]);
    net.K.push_back(K[r]);
  }
  std::vector<double> sp(n), m(n);
  for (std::size_t i = 0; i < n; ++i) {
    sp[i] = b.type(i);
    m[i] = b.mass[i];
  }
  rep.clear();
  double species_change = 0;
  net.atype = types_of(sp, m, 0.0, opt.tolerance, rep, species_change, net.type_change);
  for (const auto r : rep) {
    net.species.push_back(b.type(r));
    net.mass.push_back(b.mass[r]);
  }
  const double ftm2v = units(b.units).ftm2v;
  net.stable_dt = INFINITY;
  for (std::size_t i = 0; i < n; ++i)
    if (stiff[i] > 0) net.stable_dt = std::min(net.stable_dt, std::sqrt(2 * b.density(i) / (stiff[i] * ftm2v)));
  return net;
}

namespace {

// Box bounds along d: the periodic box, or the nodes' extent with a margin of the longest bond
// (LAMMPS shrink-wraps 's' boundaries; unused dimensions of 1D/2D bodies are fixed).
std::pair<double, double> bounds(const Body& b, const BondedNetwork& n, std::size_t d) {
  if (b.box.periodic[d] && static_cast<int>(d) < b.dimension) return {b.box.lo[d], b.box.lo[d] + b.box.len[d]};
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < b.nodes(); ++i) {
    lo = std::min(lo, b.x[3 * i + d]);
    hi = std::max(hi, b.x[3 * i + d]);
  }
  return {lo - n.max_r0, hi + n.max_r0};
}

char boundary(const Body& b, std::size_t d) {
  if (static_cast<int>(d) >= b.dimension) return 'f';
  return b.box.periodic[d] ? 'p' : 's';
}

}  // namespace

void write_bonded_data(std::ostream& o, const Body& b, const BondedNetwork& n, const std::string& header) {
  o << "LAMMPS data file (atom_style bond, bond_style harmonic) written by cg-export: bonded network of " << b.source
    << "\n";
  o << header << "\n";
  o << b.nodes() << " atoms\n"
    << n.mass.size() << " atom types\n"
    << n.bi.size() << " bonds\n"
    << n.K.size() << " bond types\n\n";
  for (std::size_t d = 0; d < 3; ++d) {
    const auto [lo, hi] = bounds(b, n, d);
    o << num(lo) << ' ' << num(hi) << ' ' << "xyz"[d] << "lo "
      << "xyz"[d] << "hi\n";
  }
  o << "\nMasses\n\n";
  for (std::size_t t = 0; t < n.mass.size(); ++t)
    o << t + 1 << ' ' << num(n.mass[t]) << "  # species " << n.species[t] << '\n';
  o << "\nBond Coeffs # harmonic\n\n";
  for (std::size_t t = 0; t < n.K.size(); ++t) o << t + 1 << ' ' << num(n.K[t]) << ' ' << num(n.r0[t]) << '\n';
  o << "\nAtoms # bond\n\n";
  for (std::size_t i = 0; i < b.nodes(); ++i)
    o << b.node_id(i) << " 1 " << n.atype[i] << ' ' << num(b.x[3 * i]) << ' ' << num(b.x[3 * i + 1]) << ' '
      << num(b.x[3 * i + 2]) << '\n';
  o << "\nVelocities\n\n";
  for (std::size_t i = 0; i < b.nodes(); ++i) {
    o << b.node_id(i);
    for (std::size_t d = 0; d < 3; ++d)
      o << ' ' << num(b.velocity.empty() || static_cast<int>(d) >= b.dimension ? 0.0 : b.velocity[3 * i + d]);
    o << '\n';
  }
  o << "\nBonds\n\n";
  for (std::size_t q = 0; q < n.bi.size(); ++q)
    o << q + 1 << ' ' << n.btype[q] << ' ' << b.node_id(n.bi[q]) << ' ' << b.node_id(n.bj[q]) << '\n';
}

void write_bonded_input(std::ostream& o, const Body& b, const BondedNetwork& n, const BondedOptions& opt,
                        const std::string& data_file, const std::string& header) {
  const double dt = opt.dt > 0 ? opt.dt : 0.5 * n.stable_dt;
  const std::int64_t thermo = opt.thermo_every > 0 ? opt.thermo_every : std::max<std::int64_t>(1, opt.steps / 10);
  const std::int64_t dump = opt.dump_every > 0 ? opt.dump_every : std::max<std::int64_t>(1, opt.steps);
  // Ghost atoms must reach every bond partner, stretched bonds included.
  const double skin = 0.1 * n.max_r0, comm = 1.001 * (1.5 * n.max_r0 + skin);
  o << header;
  o << "# The bonded network of " << b.source
    << " (cg-pd model pmb_bond): E = K (r - r0)^2 per bond, K = V_i V_j c / (2 r0).\n";
  o << "# Run: mpirun -np N lmp -in <this file>. Stable time step estimate " << num(n.stable_dt) << ".\n";
  o << "units " << b.units << "\ndimension 3\nboundary";
  for (std::size_t d = 0; d < 3; ++d) o << ' ' << boundary(b, d);
  o << "\natom_style bond\nbond_style harmonic\n";
  o << "special_bonds lj/coul 1.0 1.0 1.0  # no pair style: nothing to exclude, and no 1-3/1-4 lists\n";
  o << "read_data " << data_file << "\n";
  o << "comm_modify cutoff " << num(comm) << "  # 1.5 x the longest bond + skin: ghosts reach every partner\n";
  o << "neighbor " << num(skin) << " bin\nneigh_modify every 1 delay 0 check yes\n";
  o << "fix 1 all nve\ntimestep " << num(dt) << "\n";
  o << "thermo_style custom step ke pe ebond etotal\nthermo_modify norm no format float %.17g\nthermo " << thermo
    << "\n";
  o << "dump 1 all custom " << dump << " dump.bonds id xu yu zu vx vy vz fx fy fz\n";
  o << "dump_modify 1 format float %.17g sort id\n";
  o << "run " << opt.steps << "\n";
}

CentralProjection central_projection(const Body& b) {
  if (!b.has_bonds()) throw Error(b.source + ": central projection: the body has no bonds");
  Body c = b;
  c.state = false;  // the network has no many-body state term (LAMMPS bonds are pairwise)
  CentralProjection p;
  const double V = b.total_volume();
  // The reference force -dU/dy_K of U's f0 term: each entry I -> J pushes I by 1/2 V_I V_J f0
  // and J by the opposite (no assumption that the entries mirror each other).
  std::vector<Eigen::Vector3d> F(b.nodes(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(b.partner[k]);
      const Eigen::Vector3d z(b.zeta[3 * k], b.zeta[3 * k + 1], b.zeta[3 * k + 2]),
          f0(b.f0[3 * k], b.f0[3 * k + 1], b.f0[3 * k + 2]);
      const Eigen::Vector3d e = z.normalized();
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * k]);
      const Eigen::Matrix3d Cc = e.dot(C * e) * e * e.transpose();
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s) c.C[9 * k + static_cast<std::size_t>(3 * r + s)] = Cc(r, s);
      for (std::size_t d = 0; d < 3; ++d) c.f0[3 * k + d] = 0;
      const double vv = b.volume[i] * b.volume[j];
      p.prestress += 0.5 * vv * f0 * z.transpose() / V;
      F[i] += 0.5 * vv * f0;
      F[j] -= 0.5 * vv * f0;
    }
  for (const auto& f : F) p.max_residual_force = std::max(p.max_residual_force, f.norm());
  p.full = body::elastic_tensor(b);
  p.central = body::elastic_tensor(c);
  return p;
}

std::string CentralProjection::text() const {
  auto cubic = [](const Eigen::Matrix<double, 9, 9>& c) {
    auto cs = [&](int i, int j, int k, int l) {
      return 0.25 *
             (c(3 * i + j, 3 * k + l) + c(3 * j + i, 3 * k + l) + c(3 * i + j, 3 * l + k) + c(3 * j + i, 3 * l + k));
    };
    return std::array<double, 3>{(cs(0, 0, 0, 0) + cs(1, 1, 1, 1) + cs(2, 2, 2, 2)) / 3,
                                 (cs(0, 0, 1, 1) + cs(0, 0, 2, 2) + cs(1, 1, 2, 2)) / 3,
                                 (cs(1, 2, 1, 2) + cs(0, 2, 0, 2) + cs(0, 1, 0, 1)) / 3};
  };
  const auto f = cubic(full), c = cubic(central);
  std::ostringstream o;
  o.precision(7);
  o << "elastic constants (cubic averages) C11 C12 C44: the body (full C, f0 and any state term) " << f[0] << ' '
    << f[1] << ' ' << f[2] << "; the network's central projection " << c[0] << ' ' << c[1] << ' ' << c[2]
    << " (relative change " << (c[0] - f[0]) / f[0] << ' ' << (c[1] - f[1]) / fmax_abs(f[1], 1e-300) << ' '
    << (c[2] - f[2]) / fmax_abs(f[2], 1e-300) << ")\n";
  o << "reference stress of f0 (dropped), mean normal " << prestress.trace() / 3 << ", largest node residual force "
    << max_residual_force << "\n";
  return o.str();
}

}  // namespace cg::exporter
