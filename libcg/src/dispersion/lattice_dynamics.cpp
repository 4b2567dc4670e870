#include "cg/dispersion/lattice_dynamics.hpp"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "cg/core/config.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/md/lammps_session.hpp"
#include "cg/md/run.hpp"
#include "cg/parallel/mpi.hpp"

namespace cg::dispersion {
namespace fs = std::filesystem;
namespace {
using V3 = Eigen::Vector3d;

// Single-linkage clusters of each invariant (gaps above rel_tol x its largest magnitude), then
// one class per distinct tuple of cluster ids.
std::vector<int> cluster_classes(const std::vector<std::vector<double>>& inv, std::size_t N, double rel_tol) {
  std::vector<std::vector<int>> ids(N);
  for (const auto& v : inv) {
    double scale = 0;
    for (double x : v) scale = std::max(scale, std::abs(x));
    std::vector<std::size_t> order(N);
    for (std::size_t i = 0; i < N; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
    int id = 0;
    for (std::size_t k = 0; k < N; ++k) {
      if (k > 0 && v[order[k]] - v[order[k - 1]] > rel_tol * scale) ++id;
      ids[order[k]].push_back(id);
    }
  }
  std::map<std::vector<int>, int> cls;
  std::vector<int> out(N);
  for (std::size_t i = 0; i < N; ++i) out[i] = cls.emplace(ids[i], static_cast<int>(cls.size())).first->second;
  return out;
}

std::string brief(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

// Shortest images x_j - x_a + H L (L over -1..1 around the minimum image) within a relative
// 1e-6 of the shortest: the supercell term is shared equally between them.
std::vector<V3> shortest_images(const Box& box, int dim, const V3& d) {
  const V3 d0 = box.minimum_image(d);
  const Eigen::Matrix3d H = box.h();
  std::vector<V3> all;
  double best = std::numeric_limits<double>::infinity();
  for (int l0 = -1; l0 <= 1; ++l0)
    for (int l1 = (dim > 1 ? -1 : 0); l1 <= (dim > 1 ? 1 : 0); ++l1)
      for (int l2 = (dim > 2 ? -1 : 0); l2 <= (dim > 2 ? 1 : 0); ++l2) {
        all.push_back(d0 + H * V3(l0, l1, l2));
        best = std::min(best, all.back().norm());
      }
  std::vector<V3> out;
  for (const auto& v : all)
    if (v.norm() <= best * (1 + 1e-6) + 1e-12) out.push_back(v);
  return out;
}

// LAMMPS' pair_coeff for eam, eam/alloy and eam/fs sets each type's mass from the potential file
// (funcfl line 2; setfl: the first line of each element block), overriding the spec's masses.
std::vector<double> eam_file_masses(const md::MdSpec& s) {
  std::ifstream in(s.potential.file);
  if (!in) throw Error(s.potential.file + ": cannot read the EAM file");
  std::string line;
  std::getline(in, line);  // comment
  if (s.potential.style == "eam") {
    int z = 0;
    double m = 0;
    if (!(in >> z >> m) || !(m > 0)) throw Error(s.potential.file + ":2: expected 'atomic-number mass ...'");
    return std::vector<double>(s.masses.size(), m);
  }
  std::getline(in, line);
  std::getline(in, line);
  std::size_t nel = 0;
  std::vector<std::string> els;
  in >> nel;
  for (std::size_t i = 0; i < nel; ++i) {
    std::string e;
    in >> e;
    els.push_back(e);
  }
  std::size_t nrho = 0, nr = 0;
  double drho = 0, dr = 0, cut = 0;
  if (!(in >> nrho >> drho >> nr >> dr >> cut)) throw Error(s.potential.file + ":5: malformed setfl header");
  std::vector<double> mass(nel);
  const std::size_t per = nrho + (s.potential.style == "eam/fs" ? nel : 1) * nr;
  for (std::size_t e = 0; e < nel; ++e) {
    double z = 0, a = 0, skip = 0;
    std::string lat;
    if (!(in >> z >> mass[e] >> a >> lat))
      throw Error(s.potential.file + ": malformed element block " + std::to_string(e + 1));
    for (std::size_t k = 0; k < per; ++k) in >> skip;
  }
  std::vector<double> out;
  for (const auto& el : s.potential.elements) {
    const auto it = std::find(els.begin(), els.end(), el);
    if (it == els.end()) throw Error(s.potential.file + ": no element " + el);
    out.push_back(mass[static_cast<std::size_t>(it - els.begin())]);
  }
  return out;
}
}  // namespace

std::vector<double> lammps_masses(const md::MdSpec& s) {
  if (s.potential.style.rfind("eam", 0) != 0) return s.masses;
  const auto m = eam_file_masses(s);
  for (std::size_t t = 0; t < m.size() && t < s.masses.size(); ++t)
    if (std::abs(m[t] - s.masses[t]) > 1e-12 * m[t])
      warn("spec: LAMMPS takes the mass of type " + std::to_string(t + 1) + " from " + s.potential.file + " (" +
           brief(m[t]) + "), not masses = " + brief(s.masses[t]) + " (so does cg-md's run); using the file's");
  return m;
}

LatticeMap body_lattice(const body::Body& b, const BodyLatticeOptions& opt) {
  const std::size_t N = b.nodes();
  if (N == 0) throw Error(opt.where + ": the body has no nodes");
  if (b.offsets.size() != N + 1 || b.C.size() != 9 * b.nbonds() || b.zeta.size() != 3 * b.nbonds())
    throw Error(opt.where + ": inconsistent bond arrays");
  LatticeInput in;
  in.box = b.box;
  in.dimension = b.dimension;
  in.x = &b.x;
  in.mass = b.mass;
  in.species = b.species.size() == N ? std::vector<int>(b.species.begin(), b.species.end()) : std::vector<int>{};
  in.tol = opt.tolerance > 0 ? opt.tolerance : default_tolerance(b.box, b.dimension, N);
  in.where = opt.where;
  for (std::size_t I = 0; I < N; ++I)
    if (!(b.mass[I] > 0) || !(b.volume[I] > 0) || !std::isfinite(b.mass[I]) || !std::isfinite(b.volume[I]))
      throw Error(opt.where + ": node " + std::to_string(I) + " has a non-positive or non-finite mass or volume");
  std::vector<std::vector<double>> inv(7, std::vector<double>(N, 0.0));
  for (std::size_t I = 0; I < N; ++I) {
    inv[0][I] = b.mass[I];
    inv[1][I] = b.volume[I];
    inv[2][I] = in.species.empty() ? 0 : in.species[I];
    inv[3][I] = static_cast<double>(b.offsets[I + 1] - b.offsets[I]);
    for (auto e = static_cast<std::size_t>(b.offsets[I]); e < static_cast<std::size_t>(b.offsets[I + 1]); ++e) {
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * e]);
      const Eigen::Map<const V3> z(&b.zeta[3 * e]);
      const double VJ = b.volume[static_cast<std::size_t>(b.partner[e])];
      if (!C.allFinite() || !z.allFinite())
        throw Error(opt.where + ": bond " + std::to_string(e) + " has non-finite data");
      // only the components that take part in the dynamics (the first d)
      const int d = b.dimension;
      inv[4][I] += VJ * C.topLeftCorner(d, d).trace();
      inv[5][I] += VJ * z.head(d).dot(C.topLeftCorner(d, d) * z.head(d));
      inv[6][I] += z.squaredNorm();
    }
  }
  in.cls = cluster_classes(inv, N, opt.class_tolerance);
  if (opt.cell == "box") return box_as_cell(in);
  if (opt.cell != "auto") throw UsageError(opt.where + ".cell: expected \"auto\" or \"box\", got '" + opt.cell + "'");
  try {
    return find_lattice(in);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) +
                "; nodes alike up to noise (a body from finite-temperature statistics) need a larger "
                "class_tolerance, e.g. 0.05, or cell = \"box\"");
  }
}

ForceConstants body_force_constants(const body::Body& b, const BodyLatticeOptions& opt) {
  const LatticeMap map = body_lattice(b, opt);
  ForceConstants fc;
  fc.crystal = map.crystal;
  fc.crystal.units = b.units;
  const Crystal& cr = map.crystal;
  const Eigen::Matrix3d Pinv = cr.cell.inverse();
  const double small = 1e-12 * std::max(b.horizon, 1e-300);
  const double tol = opt.tolerance > 0 ? opt.tolerance : default_tolerance(b.box, b.dimension, b.nodes());
  // Phi_{a0,bR} averaged over the periods (every node's bonds; one period for a periodic body):
  // terms keyed by (a, b, R), R from the bond vector, d = tau_b + P R - tau_a.
  struct Acc {
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero(), sum2 = Eigen::Matrix3d::Zero();
  };
  std::map<std::array<long, 5>, Acc> acc;
  for (std::size_t I = 0; I < b.nodes(); ++I) {
    const int a = map.basis[I];
    for (auto e = static_cast<std::size_t>(b.offsets[I]); e < static_cast<std::size_t>(b.offsets[I + 1]); ++e) {
      const auto J = static_cast<std::size_t>(b.partner[e]);
      const V3 z(b.zeta[3 * e], b.zeta[3 * e + 1], b.zeta[3 * e + 2]);
      if (J == I && z.norm() <= small) continue;  // a bond to itself carries no force
      const int bb = map.basis[J];
      const V3 Rf = Pinv * (z - (cr.tau[static_cast<std::size_t>(bb)] - cr.tau[static_cast<std::size_t>(a)]));
      const V3 R = Rf.array().round().matrix();
      if ((cr.cell * (Rf - R)).norm() > 2 * tol)
        throw Error(opt.where + ": bond " + std::to_string(e) + " of node " + std::to_string(I) +
                    " does not join two lattice sites (zeta off the lattice by " +
                    std::to_string((cr.cell * (Rf - R)).norm()) + ")");
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * e]);
      const Eigen::Matrix3d phi = -b.volume[I] * b.volume[J] * Eigen::Matrix3d(C);
      auto& t = acc[{a, bb, std::lround(R[0]), std::lround(R[1]), std::lround(R[2])}];
      t.sum += phi;
      t.sum2 += phi.cwiseProduct(phi);
    }
  }
  const double nc = static_cast<double>(map.ncells());
  // masses averaged over the periods too (the same for a periodic body)
  std::vector<double> msum(cr.nbasis(), 0.0);
  for (std::size_t I = 0; I < b.nodes(); ++I) msum[static_cast<std::size_t>(map.basis[I])] += b.mass[I];
  for (std::size_t a = 0; a < cr.nbasis(); ++a) fc.crystal.mass[a] = msum[a] / nc;
  double spread = 0, biggest = 0;
  for (const auto& [k, t] : acc) {
    const std::size_t a = static_cast<std::size_t>(k[0]), bb = static_cast<std::size_t>(k[1]);
    const Eigen::Matrix3d mean = t.sum / nc;
    const V3 d = cr.tau[bb] +
                 cr.cell * V3(static_cast<double>(k[2]), static_cast<double>(k[3]), static_cast<double>(k[4])) -
                 cr.tau[a];
    fc.terms.push_back({static_cast<int>(a), static_cast<int>(bb), d, mean});
    const int dm = b.dimension;  // the components that take part in the dynamics
    biggest = std::max(biggest, mean.topLeftCorner(dm, dm).cwiseAbs().maxCoeff());
    const Eigen::Matrix3d var = (t.sum2 / nc - mean.cwiseProduct(mean)).cwiseMax(0.0);
    spread = std::max(spread, var.topLeftCorner(dm, dm).cwiseSqrt().maxCoeff());
  }
  std::ostringstream o;
  o << b.kind << " body, " << b.nodes() << " nodes, " << cr.nbasis() << " per period (" << map.ncells()
    << " periods), Phi_IJ = -V_I V_J C_IJ averaged over the periods (largest spread between periods "
    << (biggest > 0 ? spread / biggest : 0.0) << " of the largest constant)";
  fc.description = o.str();
  if (biggest > 0 && spread > 1e-3 * biggest)
    warn(opt.where + ": the bonds differ between periods by up to " + brief(spread / biggest) +
         " of the largest constant (a body periodic only up to noise): the curve is that of the period-averaged bonds");
  if (cr.nbasis() > 64)
    warn(opt.where + ": " + std::to_string(cr.nbasis()) + " nodes per period (" + std::to_string(3 * cr.nbasis()) +
         "x that many branches); set class_tolerance larger if the body is periodic up to noise");
  return fc;
}

body::AtomSet spec_atoms(const md::MdSpec& s, const std::array<std::int64_t, 3>& cells) {
  if (!s.input_file.empty())
    throw UsageError("spec: lammps.input specs set up their own system; lattice dynamics needs the [lattice] keys");
  body::AtomSet a;
  a.units = s.units;
  a.dimension = s.is_chain() ? 1 : 3;
  const auto basis = md::lattice_basis(s.lattice);
  Eigen::Matrix3d H0 = Eigen::Matrix3d::Zero();
  std::array<double, 3> lo{0, 0, 0};
  if (s.is_chain()) {
    H0.diagonal() << s.a * static_cast<double>(cells[0]), 2 * s.a, 2 * s.a;
    lo = {0, -s.a, -s.a};
    a.box.periodic = {true, false, false};
  } else {
    H0.diagonal() << s.a * static_cast<double>(cells[0]), s.a * static_cast<double>(cells[1]),
        s.a * static_cast<double>(cells[2]);
  }
  // cg-md's strain: scale the box lengths, then tilts xy = e_xy ly', xz = e_xz lz', yz = e_yz lz'.
  const auto& e = s.strain;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  H.diagonal() << H0(0, 0) * (1 + e[0]), H0(1, 1) * (1 + e[1]), H0(2, 2) * (1 + e[2]);
  H(0, 1) = e[3] * H(1, 1);
  H(0, 2) = e[4] * H(2, 2);
  H(1, 2) = e[5] * H(2, 2);
  const auto periodic = a.box.periodic;
  a.box = Box::from_h(H, lo);
  a.box.periodic = periodic;
  const std::vector<double> masses = lammps_masses(s);
  auto add = [&](const V3& x0, int type) {
    const V3 sfrac = H0.inverse() * (x0 - V3(lo[0], lo[1], lo[2]));
    const V3 x = V3(lo[0], lo[1], lo[2]) + H * sfrac;
    a.mean.insert(a.mean.end(), {x[0], x[1], x[2]});
    a.mass.push_back(masses.at(static_cast<std::size_t>(type - 1)));
    a.species.push_back(type);
  };
  if (s.is_chain()) {
    for (std::int64_t i = 0; i < cells[0]; ++i) add(V3((static_cast<double>(i) + 0.5) * s.a, 0, 0), 1);
  } else {
    for (std::int64_t iz = 0; iz < cells[2]; ++iz)
      for (std::int64_t iy = 0; iy < cells[1]; ++iy)
        for (std::int64_t ix = 0; ix < cells[0]; ++ix)
          for (std::size_t b = 0; b < basis.size(); ++b)
            add(s.a * (V3(static_cast<double>(ix), static_cast<double>(iy), static_cast<double>(iz)) + basis[b]),
                s.basis_types.empty() ? 1 : s.basis_types[b]);
  }
  a.covariance.assign(3 * a.mean.size(), 0.0);
  a.potential = s.potential.to_toml();
  a.source = "spec";
  return a;
}

ForceConstants analytic_force_constants(const md::MdSpec& s) {
  if (!s.extra_commands.empty())
    warn(
        "analytic force constants: the spec's lammps.commands are not part of the analytic model (use method = "
        "\"finite_displacement\" if they change the system)");
  const body::AtomSet atoms =
      spec_atoms(s, s.is_chain() ? std::array<std::int64_t, 3>{3, 1, 1} : std::array<std::int64_t, 3>{1, 1, 1});
  const body::Body b = body::build_body(atoms);
  BodyLatticeOptions opt;
  opt.tolerance = 1e-6 * s.a;
  opt.where = "spec";
  ForceConstants fc = body_force_constants(b, opt);
  fc.description = "analytic force constants of " + s.potential.style + " (cg-body's linearization at T = 0), " +
                   s.lattice + " a = " + num(s.a);
  return fc;
}

md::MdSpec spec_from_trajectory(const std::string& path) {
  const io::H5mdReader r(path);
  const std::string text = r.meta().spec;
  if (text.empty()) throw UsageError(path + ": no cg-md spec recorded in /parameters/spec");
  try {
    return md::parse_md_spec(Config::from_string(text, path + ":/parameters/spec"));
  } catch (const UsageError& e) {
    throw UsageError(
        path + ": the recorded /parameters/spec is not a usable cg-md spec (an imported trajectory?): " + e.what());
  }
}

namespace {
// Central differences of LAMMPS' forces for atom `id` (1-based) moved by +-h along each of the
// first d axes: dF[alpha][3 j + beta] = -(F_j beta(+h) - F_j beta(-h)) / (2h) = Phi_{a alpha, j beta}.
std::vector<std::vector<double>> force_columns(md::LammpsSession& lmp, std::size_t id, int d, double h, Progress& bar) {
  lmp.command("group cg_fd id " + std::to_string(id));
  std::vector<std::vector<double>> dF(static_cast<std::size_t>(d));
  for (int al = 0; al < d; ++al) {
    auto move = [&](double dx) {
      V3 m = V3::Zero();
      m[al] = dx;
      lmp.command("displace_atoms cg_fd move " + num(m[0]) + " " + num(m[1]) + " " + num(m[2]) + " units box");
      lmp.command("run 0 post no");
      return lmp.gather_double("f", 3);
    };
    const auto Fp = move(h);
    const auto Fm = move(-2 * h);
    move(h);
    auto& col = dF[static_cast<std::size_t>(al)];
    col.resize(Fp.size());
    for (std::size_t k = 0; k < Fp.size(); ++k) col[k] = -(Fp[k] - Fm[k]) / (2 * h);
    bar.tick();
  }
  lmp.command("group cg_fd delete");
  return dF;
}

// Terms of basis site a (atom i) from its force columns: the on-site block is kept for the sum
// rule report; every other atom at its shortest image(s) in the supercell.
void add_site_terms(ForceConstants& fc, std::size_t a, std::size_t i, const std::vector<std::vector<double>>& dF,
                    const std::vector<double>& x, const Box& box, const LatticeMap& map) {
  const int d = static_cast<int>(dF.size());
  const std::size_t N = x.size() / 3;
  auto block = [&](std::size_t j) {
    Eigen::Matrix3d phi = Eigen::Matrix3d::Zero();
    for (int al = 0; al < d; ++al)
      for (int be = 0; be < 3; ++be)
        phi(al, be) = dF[static_cast<std::size_t>(al)][3 * j + static_cast<std::size_t>(be)];
    return phi;
  };
  fc.onsite_raw.resize(map.representative.size(), Eigen::Matrix3d::Zero());
  fc.onsite_raw[a] = block(i);
  // Atoms out of range differ only by summation-order round-off (~1e-16 / h): dropped.
  const double floor = 1e-11 * fc.onsite_raw[a].norm();
  const V3 xa(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
  for (std::size_t j = 0; j < N; ++j) {
    if (j == i) continue;
    const Eigen::Matrix3d phi = block(j);
    if (phi.norm() <= floor) continue;
    const auto imgs = shortest_images(box, d, V3(x[3 * j], x[3 * j + 1], x[3 * j + 2]) - xa);
    for (const auto& dv : imgs)
      fc.terms.push_back({static_cast<int>(a), map.basis[j], dv, phi / static_cast<double>(imgs.size())});
  }
}
}  // namespace

ForceConstants finite_displacement_force_constants(const md::MdSpec& spec, const FdOptions& opt) {
  if (!spec.input_file.empty())
    throw UsageError(opt.where +
                     ": lammps.input specs set up their own system; finite displacements need the [lattice] keys");
  md::MdSpec s = spec;  // the crystal at rest: no thermostat, no velocities
  s.ensemble = "nve";
  s.temperature = 0;
  for (std::size_t j = 0; j < 3; ++j)
    if (opt.supercell[j] > 0) s.replicate[j] = opt.supercell[j];
  ensure_mpi();
  const fs::path tmp = fs::temp_directory_path();
  const std::string stem = "cg-dispersion-" + std::to_string(::getpid());
  const fs::path log = tmp / (stem + ".lammps.log");  // kept when LAMMPS fails (its exit note names it)
  ForceConstants fc;
  {
    io::AtomicOutput data(tmp / (stem + ".data"));  // never committed: removed on any exit
    md::write_system_data(s, data.temp_path());
    md::LammpsSession lmp(MPI_COMM_SELF, log.string(), false);
    lmp.commands(md::setup_commands(s, data.temp_path().string()));
    lmp.commands(s.extra_commands);
    lmp.command("run 0 post no");
    const auto N = static_cast<std::size_t>(lmp.natoms());
    const std::vector<double> x = lmp.gather_double("x", 3);
    const std::vector<int> type = lmp.gather_int("type", 1);
    const auto tm = lmp.type_masses();
    LatticeInput in;
    in.box = lmp.box();
    in.dimension = s.is_chain() ? 1 : 3;
    in.x = &x;
    in.cls = type;
    in.species = type;
    for (int t : type) in.mass.push_back(tm.at(static_cast<std::size_t>(t)));
    const double spacing = default_tolerance(in.box, in.dimension, N) / 0.15;  // (V/N)^(1/d)
    in.tol = 1e-4 * spacing;
    in.where = opt.where;
    const LatticeMap map = find_lattice(in);
    const double h = opt.displacement > 0 ? opt.displacement : 1e-3 * spacing;
    fc.crystal = map.crystal;
    fc.crystal.units = s.units;
    Progress bar("finite displacements", map.representative.size() * static_cast<std::size_t>(in.dimension));
    for (std::size_t a = 0; a < map.representative.size(); ++a) {
      const std::size_t i = map.representative[a];
      add_site_terms(fc, a, i, force_columns(lmp, i + 1, in.dimension, h, bar), x, in.box, map);
    }
    bar.done();
    std::ostringstream o;
    o << "central finite displacements h = " << num(h) << " through LAMMPS " << lmp.version() << " on " << N
      << " atoms (" << s.replicate[0];
    if (!s.is_chain()) o << "x" << s.replicate[1] << "x" << s.replicate[2];
    o << " cells), " << s.potential.style << ", " << s.lattice << " a = " << num(s.a);
    fc.description = o.str();
  }
  std::error_code ec;
  fs::remove(log, ec);
  return fc;
}

}  // namespace cg::dispersion
