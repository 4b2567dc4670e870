#include "cg/body/tdep.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/core/units.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"

namespace cg::body {

namespace {
std::size_t first_index(long first, std::size_t n, const std::string& where) {
  const long f = first < 0 ? static_cast<long>(n) + first : first;
  if (f < 0 || f >= static_cast<long>(n))
    throw UsageError(where + ": first frame " + std::to_string(first) + " is outside the " + std::to_string(n) +
                     " frames");
  return static_cast<std::size_t>(f);
}

// Forces of one frame: the stored ones, or the potential's.
void frame_forces(const Frame& fr, const potential::Potential* pot, const TrajectoryMeta& meta,
                  std::vector<double>& out) {
  if (!fr.f.empty()) {
    out = fr.f;
    return;
  }
  const auto nl = potential::build_neighbours(fr.box, fr.x, pot->cutoff(), pot->topology());
  out = potential::evaluate(*pot, nl, meta.species).force;
}
}  // namespace

double trajectory_temperature(const std::filesystem::path& traj, long first) {
  io::H5mdReader r(traj);
  const std::size_t f0 = first_index(first, r.frames(), traj.string());
  if (r.has_thermo() && r.root().exists("observables/temperature/value")) {
    const auto T = r.observable("temperature");
    double s = 0;
    std::size_t n = 0;
    for (std::size_t k = f0; k < T.size(); ++k)
      if (std::isfinite(T[k])) s += T[k], ++n;
    if (n > 0) return s / static_cast<double>(n);
  }
  if (!r.has_velocity()) return 0;
  const auto& m = r.meta();
  const UnitSystem& u = units(m.units);
  double ke = 0;
  Frame fr;
  for (std::size_t k = f0; k < r.frames(); ++k) {
    r.frame_into(k, fr);
    for (std::size_t i = 0; i < m.natoms(); ++i)
      for (int c = 0; c < 3; ++c) ke += 0.5 * u.mvv2e * m.mass[i] * fr.v[3 * i + c] * fr.v[3 * i + c];
  }
  const double dof = 3.0 * static_cast<double>(m.natoms()) - 3;
  return 2 * ke / (static_cast<double>(r.frames() - f0) * dof * u.boltz);
}

namespace {
// Mean of the recorded pressure tensors (LAMMPS pressure units) over frames [f0, end), or none.
std::optional<Eigen::Matrix3d> mean_pressure_tensor(const io::H5mdReader& r, std::size_t f0) {
  if (!r.root().exists("observables/pressure_tensor/value")) return std::nullopt;
  const auto P = r.observable("pressure_tensor");
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  std::size_t n = 0;
  for (std::size_t k = f0; 9 * (k + 1) <= P.size(); ++k) {
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> p(&P[9 * k]);
    if (!p.allFinite()) continue;
    s += p;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return Eigen::Matrix3d(s / static_cast<double>(n));
}
}  // namespace

Eigen::Matrix3d trajectory_stress(const std::filesystem::path& traj, long first, const potential::Potential* pot,
                                  std::string* source) {
  io::H5mdReader r(traj);
  const std::size_t f0 = first_index(first, r.frames(), traj.string());
  const UnitSystem& u = units(r.meta().units);
  if (const auto P = mean_pressure_tensor(r, f0)) {
    if (source) *source = "thermo";
    return -*P / u.nktv2p;
  }
  if (!pot) {
    if (source) *source = "none";
    return Eigen::Matrix3d::Zero();
  }
  // sigma = -(W + K) / V per frame: W the potential's virial [E], K = sum m v v^T (velocities
  // recorded) or N k_B T I.
  const auto& m = r.meta();
  const bool vel = r.has_velocity();
  const Eigen::Matrix3d kT =
      static_cast<double>(m.natoms()) * u.boltz * trajectory_temperature(traj, first) * Eigen::Matrix3d::Identity();
  r.set_read_parts(vel, false);
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  Frame fr;
  for (std::size_t k = f0; k < r.frames(); ++k) {
    r.frame_into(k, fr);
    const auto nl = potential::build_neighbours(fr.box, fr.x, pot->cutoff(), pot->topology());
    const Eigen::Matrix3d W = potential::evaluate(*pot, nl, m.species).virial;
    Eigen::Matrix3d K = kT;
    if (vel) {
      K.setZero();
      for (std::size_t i = 0; i < m.natoms(); ++i) {
        const Eigen::Map<const Eigen::Vector3d> v(&fr.v[3 * i]);
        K += u.mvv2e * m.mass[i] * v * v.transpose();
      }
    }
    s -= (W + K) / std::abs(fr.box.h().determinant());
  }
  if (source) *source = "potential";
  return s / static_cast<double>(r.frames() - f0);
}

namespace {
// The atom set of the samples: units, masses, species, potential (or an inert placeholder), the
// mean positions and <u u^T>; turns s.u into displacements from the means.
void atoms_from_samples(ForceSamples& s, const TrajectoryMeta& meta, const std::string& where) {
  const std::size_t F = s.frames, N = meta.natoms();
  AtomSet& a = s.atoms;
  a.units = meta.units;
  a.dimension = 3;
  a.mass = meta.mass;
  a.species = meta.species;
  s.has_potential = !meta.potential.empty();
  // Without a recorded potential the atom set carries an inert placeholder (zero energy): the
  // body's bonds come from the forces, and tdep.cutoff must be given.
  a.potential =
      s.has_potential ? meta.potential : std::string("style = \"lj/cut\"\nepsilon = 0.0\nsigma = 1.0\ncutoff = 1.0\n");
  a.source = where;
  a.mean.assign(3 * N, 0.0);
  for (std::size_t t = 0; t < F; ++t)
    for (std::size_t k = 0; k < 3 * N; ++k) a.mean[k] += s.u[t * 3 * N + k] / static_cast<double>(F);
  a.covariance.assign(9 * N, 0.0);
  for (std::size_t t = 0; t < F; ++t)
    for (std::size_t i = 0; i < N; ++i) {
      double* u = &s.u[t * 3 * N + 3 * i];
      for (int c = 0; c < 3; ++c) u[c] -= a.mean[3 * i + c];
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q) a.covariance[9 * i + 3 * p + q] += u[p] * u[q] / static_cast<double>(F);
    }
}
}  // namespace

ForceSamples read_force_samples(const std::filesystem::path& traj, long first) {
  const std::string where = traj.string();
  io::H5mdReader r(traj);
  const TrajectoryMeta& meta = r.meta();
  const std::size_t f0 = first_index(first, r.frames(), where), F = r.frames() - f0, N = meta.natoms();
  if (F < 2)
    throw Error(where + ": tdep needs at least 2 frames, " + std::to_string(F) + " from frame " + std::to_string(f0));
  if (meta.dimension != 3) throw UsageError(where + ": tdep force constants are implemented for 3D crystals only");
  std::unique_ptr<potential::Potential> pot;
  if (!r.has_force()) {
    if (meta.potential.empty())
      throw UsageError(where +
                       ": the trajectory has no forces (cg-md run.forces = true) and no potential to evaluate them");
    pot = potential::make_potential_from_toml(meta.potential, where + ": potential");
  }
  r.set_read_parts(false, false);
  ForceSamples s;
  s.frames = F;
  s.forces_from_trajectory = r.has_force();
  s.u.resize(F * 3 * N);
  s.f.resize(F * 3 * N);
  double mtot = 0;
  for (double m : meta.mass) mtot += m;
  Frame fr;
  std::vector<double> force;
  Eigen::Vector3d com0 = Eigen::Vector3d::Zero();
  for (std::size_t t = 0; t < F; ++t) {
    r.frame_into(f0 + t, fr);
    if (fr.image.empty()) fr.image.assign(3 * N, 0);
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < N; ++i) com += meta.mass[i] * fr.unwrapped(i) / mtot;
    if (t == 0) {
      com0 = com;
      s.atoms.box = fr.box;
    }
    const double jump = 0.25 * std::min({fr.box.len[0], fr.box.len[1], fr.box.len[2]});
    for (std::size_t i = 0; i < N; ++i) {
      const Eigen::Vector3d x = fr.unwrapped(i) - (com - com0);
      for (int c = 0; c < 3; ++c) {
        double& slot = s.u[t * 3 * N + 3 * i + c];
        slot = x[c];
        if (t > 0 && std::abs(slot - s.u[(t - 1) * 3 * N + 3 * i + c]) > jump)
          throw Error(where + ": frame " + std::to_string(f0 + t) + ": atom " + std::to_string(i) +
                      " jumps by more than a quarter of the box since the previous frame (image flags missing?)");
      }
    }
    frame_forces(fr, pot.get(), meta, force);
    if (force.size() != 3 * N)
      throw Error(where + ": frame " + std::to_string(f0 + t) + " has the wrong number of forces");
    for (std::size_t k = 0; k < 3 * N; ++k) {
      if (!std::isfinite(force[k]) || !std::isfinite(s.u[t * 3 * N + k]))
        throw Error(where + ": frame " + std::to_string(f0 + t) + ": non-finite position or force of atom " +
                    std::to_string(k / 3));
      s.f[t * 3 * N + k] = force[k];
    }
  }
  atoms_from_samples(s, meta, where);
  AtomSet& a = s.atoms;
  a.temperature = trajectory_temperature(traj, first);
  std::unique_ptr<potential::Potential> spot;
  if (s.has_potential && !pot) spot = potential::make_potential_from_toml(meta.potential, where + ": potential");
  s.stress = trajectory_stress(traj, first, pot ? pot.get() : spot.get(), &s.stress_source);
  return s;
}

// ---------------------------------------------------------------------------------------------
namespace {
using Mat9 = Eigen::Matrix<double, 9, 9>;
using Vec9 = Eigen::Matrix<double, 9, 1>;

// vec(G M G^T) = kron(G) vec(M), row-major vec; transposition as a permutation.
Mat9 conj_map(const Eigen::Matrix3d& G, bool transpose) {
  Mat9 K;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c)
        for (int d = 0; d < 3; ++d) K(transpose ? 3 * b + a : 3 * a + b, 3 * c + d) = G(a, c) * G(b, d);
  return K;
}
Eigen::Matrix3d unvec(const Vec9& v) {
  Eigen::Matrix3d M;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) M(a, b) = v[3 * a + b];
  return M;
}

// The 48 operations of the cubic point group m3m (signed permutation matrices).
std::vector<Eigen::Matrix3d> cubic_operations() {
  std::vector<Eigen::Matrix3d> ops;
  int p[3] = {0, 1, 2};
  do {
    for (int s = 0; s < 8; ++s) {
      Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) g(r, p[r]) = (s >> r & 1) ? -1 : 1;
      ops.push_back(g);
    }
  } while (std::next_permutation(p, p + 3));
  return ops;
}

double half_width(const Box& box) {
  const Eigen::Matrix3d H = box.h();
  const double V = std::abs(H.determinant());
  double w = std::numeric_limits<double>::infinity();
  for (int d = 0; d < 3; ++d) {
    if (!box.periodic[d]) continue;
    w = std::min(w, V / H.col((d + 1) % 3).cross(H.col((d + 2) % 3)).norm());
  }
  return 0.5 * w;
}

// Lattice vectors within the cutoff: cluster the mean-position pair vectors of every atom.
struct Lattice {
  std::vector<Eigen::Vector3d> R;
  std::vector<std::vector<std::int32_t>> partner;
  std::vector<std::vector<Eigen::Vector3d>> vec;
  double dnn = 0;
};

Lattice find_lattice(const AtomSet& a, double cutoff, double tol_frac) {
  const std::size_t N = a.natoms();
  const double hw = half_width(a.box);
  auto nl0 = potential::build_neighbours(a.box, a.mean, std::min(cutoff, hw * (1 - 1e-9)));
  Lattice L;
  L.dnn = std::numeric_limits<double>::infinity();
  for (std::size_t e = 0; e < nl0.size(); ++e)
    L.dnn = std::min(L.dnn, Eigen::Vector3d(nl0.d[3 * e], nl0.d[3 * e + 1], nl0.d[3 * e + 2]).norm());
  if (!std::isfinite(L.dnn)) throw UsageError("tdep: cutoff " + std::to_string(cutoff) + " holds no neighbours");
  const double tol = tol_frac * L.dnn;
  const auto nl = potential::build_neighbours(a.box, a.mean, std::min(cutoff + tol, hw * (1 - 1e-9)));
  std::vector<Eigen::Vector3d> seed, sum;
  std::vector<std::vector<std::pair<std::int32_t, std::int32_t>>> members;  // (i, j)
  std::vector<std::vector<Eigen::Vector3d>> mv;
  auto put = [&](std::int32_t i, std::int32_t j, const Eigen::Vector3d& d) {
    std::size_t k = 0;
    while (k < seed.size() && (seed[k] - d).norm() > tol) ++k;
    if (k == seed.size()) {
      seed.push_back(d);
      sum.push_back(Eigen::Vector3d::Zero());
      members.emplace_back();
      mv.emplace_back();
    }
    sum[k] += d;
    members[k].push_back({i, j});
    mv[k].push_back(d);
  };
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
      const Eigen::Vector3d d(nl.d[3 * e], nl.d[3 * e + 1], nl.d[3 * e + 2]);
      put(static_cast<std::int32_t>(i), nl.j[e], d);
      put(nl.j[e], static_cast<std::int32_t>(i), -d);
    }
  std::vector<std::size_t> order;
  for (std::size_t k = 0; k < seed.size(); ++k)
    if ((sum[k] / static_cast<double>(members[k].size())).norm() <= cutoff) order.push_back(k);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return sum[x].norm() / members[x].size() < sum[y].norm() / members[y].size();
  });
  for (const std::size_t k : order) {
    const Eigen::Vector3d R = sum[k] / static_cast<double>(members[k].size());
    std::vector<std::int32_t> part(N, -1);
    std::vector<Eigen::Vector3d> v(N);
    for (std::size_t m = 0; m < members[k].size(); ++m) {
      const auto [i, j] = members[k][m];
      if (part[static_cast<std::size_t>(i)] >= 0)
        throw Error(a.source + ": tdep: atom " + std::to_string(i) + " has two neighbours at lattice vector (" +
                    std::to_string(R[0]) + ", " + std::to_string(R[1]) + ", " + std::to_string(R[2]) +
                    "): not a monatomic Bravais lattice within the tolerance");
      part[static_cast<std::size_t>(i)] = j;
      v[static_cast<std::size_t>(i)] = mv[k][m];
    }
    for (std::size_t i = 0; i < N; ++i)
      if (part[i] < 0)
        throw Error(a.source + ": tdep: atom " + std::to_string(i) + " has no neighbour at lattice vector (" +
                    std::to_string(R[0]) + ", " + std::to_string(R[1]) + ", " + std::to_string(R[2]) +
                    "): the mean positions are not a monatomic Bravais lattice");
    L.R.push_back(R);
    L.partner.push_back(std::move(part));
    L.vec.push_back(std::move(v));
  }
  return L;
}

// Point operations mapping the lattice vectors onto themselves; img[g][r] the image of R[r].
struct Symmetry {
  std::vector<Eigen::Matrix3d> ops;
  std::vector<std::vector<std::size_t>> img;
  std::vector<std::size_t> neg;
};

Symmetry find_symmetry(const Lattice& L, double tol) {
  auto match = [&](const Eigen::Vector3d& v) -> long {
    for (std::size_t r = 0; r < L.R.size(); ++r)
      if ((L.R[r] - v).norm() < tol) return static_cast<long>(r);
    return -1;
  };
  Symmetry s;
  for (const auto& g : cubic_operations()) {
    std::vector<std::size_t> im(L.R.size());
    bool ok = true;
    for (std::size_t r = 0; r < L.R.size() && ok; ++r) {
      const long k = match(g * L.R[r]);
      ok = k >= 0;
      if (ok) im[r] = static_cast<std::size_t>(k);
    }
    if (!ok) continue;
    s.ops.push_back(g);
    s.img.push_back(std::move(im));
  }
  for (const auto& R : L.R) {
    const long k = match(-R);
    if (k < 0) throw Error("tdep: lattice vector without its opposite (internal error)");
    s.neg.push_back(static_cast<std::size_t>(k));
  }
  return s;
}

// One orbit: members with their map Phi(r) = T^t(G Phi0 G^T), and the parameter basis of Phi0.
struct Orbit {
  std::vector<std::size_t> members;
  std::vector<Mat9> map;    // per member
  std::vector<Vec9> basis;  // orthonormal basis of the allowed Phi0
};

Orbit build_orbit(std::size_t r0, const Symmetry& s, std::vector<int>& seen) {
  Orbit o;
  std::vector<long> where(seen.size(), -1);
  auto visit = [&](std::size_t r, const Mat9& m) {
    where[r] = static_cast<long>(o.members.size());
    seen[r] = 1;
    o.members.push_back(r);
    o.map.push_back(m);
  };
  visit(r0, Mat9::Identity());
  Mat9 K = Mat9::Zero();  // sum of constraint normal matrices
  auto link = [&](std::size_t r, const Mat9& m) {
    if (where[r] < 0) return visit(r, m);
    const Mat9 D = m - o.map[static_cast<std::size_t>(where[r])];
    K += D.transpose() * D;
  };
  const Mat9 T = conj_map(Eigen::Matrix3d::Identity(), true);
  for (std::size_t k = 0; k < o.members.size(); ++k) {
    const std::size_t r = o.members[k];
    for (std::size_t g = 0; g < s.ops.size(); ++g) link(s.img[g][r], Mat9(conj_map(s.ops[g], false) * o.map[k]));
    link(s.neg[r], Mat9(T * o.map[k]));
  }
  Eigen::SelfAdjointEigenSolver<Mat9> es(K);
  const double big = std::max(1.0, es.eigenvalues().cwiseAbs().maxCoeff());
  for (int k = 0; k < 9; ++k)
    if (es.eigenvalues()(k) < 1e-9 * big) o.basis.push_back(es.eigenvectors().col(k));
  return o;
}

// Normal equations of the fit: G theta = h; ff = sum |f|^2.
struct Normal {
  Eigen::MatrixXd G;
  Eigen::VectorXd h;
  double ff = 0;
};

// Per lattice vector: the parameters it depends on and their 3x3 blocks.
struct Term {
  std::size_t p;
  Eigen::Matrix3d M;
};

Normal accumulate(const ForceSamples& s, const Lattice& L, const std::vector<std::vector<Term>>& terms, std::size_t P) {
  const std::size_t N = s.atoms.natoms(), F = s.frames;
  const int nt = omp_get_max_threads();
  std::vector<Normal> part(static_cast<std::size_t>(nt));
#pragma omp parallel num_threads(nt)
  {
    Normal& n = part[static_cast<std::size_t>(omp_get_thread_num())];
    n.G = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(P), static_cast<Eigen::Index>(P));
    n.h = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(P));
    Eigen::MatrixXd A(3, static_cast<Eigen::Index>(P));
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < F; ++t) {
      const double* u = &s.u[t * 3 * N];
      const double* f = &s.f[t * 3 * N];
      for (std::size_t i = 0; i < N; ++i) {
        A.setZero();
        const Eigen::Map<const Eigen::Vector3d> ui(u + 3 * i);
        for (std::size_t r = 0; r < L.R.size(); ++r) {
          const Eigen::Vector3d du =
              Eigen::Map<const Eigen::Vector3d>(u + 3 * static_cast<std::size_t>(L.partner[r][i])) - ui;
          for (const Term& tm : terms[r]) A.col(static_cast<Eigen::Index>(tm.p)) -= tm.M * du;
        }
        const Eigen::Map<const Eigen::Vector3d> fi(f + 3 * i);
        n.G.noalias() += A.transpose() * A;
        n.h.noalias() += A.transpose() * fi;
        n.ff += fi.squaredNorm();
      }
    }
  }
  Normal out = part[0];
  for (std::size_t k = 1; k < part.size(); ++k) {
    out.G += part[k].G;
    out.h += part[k].h;
    out.ff += part[k].ff;
  }
  return out;
}

double default_cutoff(const AtomSet& a) {
  auto pot = potential::make_potential_from_toml(a.potential, a.source + ": potential");
  double smax2 = 0;
  for (std::size_t k = 0; k < a.natoms(); ++k) {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> S(&a.covariance[9 * k]);
    smax2 = std::max(smax2, S.trace());
  }
  const double rc = pot->cutoff();
  return (pot->embedded() ? 2 * rc : rc) + 6 * std::sqrt(2 * smax2 / 3);
}
}  // namespace

TdepFit fit_force_constants(const ForceSamples& s, const TdepOptions& opt) {
  const AtomSet& a = s.atoms;
  a.validate();
  if (!(opt.tolerance > 0 && opt.tolerance < 0.5)) throw UsageError("tdep.tolerance: must be in (0, 0.5)");
  if (opt.cutoff < 0 || !std::isfinite(opt.cutoff)) throw UsageError("tdep.cutoff: must be positive and finite");
  const double hw = half_width(a.box);
  double cutoff = opt.cutoff;
  if (cutoff == 0) {
    if (!s.has_potential) throw UsageError(a.source + ": tdep.cutoff: needed when the trajectory records no potential");
    cutoff = default_cutoff(a);
    // Keep the shells clear of the half-box width, where a pair and its image alias.
    const double cap = hw * (1 - opt.tolerance);
    if (cutoff > cap) {
      warn("cg-body: tdep cutoff " + std::to_string(cutoff) + " capped at " + std::to_string(cap) +
           " (below half the box width; a larger box fits longer force constants)");
      cutoff = cap;
    }
  } else if (cutoff >= hw) {
    throw UsageError("tdep.cutoff: " + std::to_string(cutoff) + " reaches half the box width " + std::to_string(hw) +
                     " (a pair and its periodic image would share one force constant)");
  }
  const Lattice L = find_lattice(a, cutoff, opt.tolerance);
  const Symmetry sym = find_symmetry(L, opt.tolerance * L.dnn);
  std::vector<int> seen(L.R.size(), 0);
  std::vector<Orbit> orbits;
  std::vector<std::vector<Term>> terms(L.R.size());
  std::size_t P = 0;
  for (std::size_t r = 0; r < L.R.size(); ++r) {
    if (seen[r]) continue;
    orbits.push_back(build_orbit(r, sym, seen));
    const Orbit& o = orbits.back();
    for (std::size_t m = 0; m < o.members.size(); ++m)
      for (std::size_t p = 0; p < o.basis.size(); ++p)
        terms[o.members[m]].push_back({P + p, unvec(o.map[m] * o.basis[p])});
    P += o.basis.size();
  }
  const Normal n = accumulate(s, L, terms, P);
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(n.G);
  cod.setThreshold(1e-12);
  if (cod.rank() < static_cast<Eigen::Index>(P))
    throw Error(a.source + ": tdep: the samples determine only " + std::to_string(cod.rank()) + " of the " +
                std::to_string(P) + " force-constant parameters (more frames, or a shorter tdep.cutoff)");
  const Eigen::VectorXd theta = cod.solve(n.h);

  TdepFit fit;
  fit.cutoff = cutoff;
  fit.symmetry_operations = static_cast<int>(sym.ops.size());
  fit.R = L.R;
  fit.partner = L.partner;
  fit.vec = L.vec;
  fit.Phi.assign(L.R.size(), Eigen::Matrix3d::Zero());
  for (std::size_t r = 0; r < L.R.size(); ++r)
    for (const Term& tm : terms[r]) fit.Phi[r] += theta[static_cast<Eigen::Index>(tm.p)] * tm.M;
  for (const Orbit& o : orbits)
    fit.orbits.push_back({L.R[o.members[0]], fit.Phi[o.members[0]], static_cast<int>(o.members.size()),
                          static_cast<int>(o.basis.size())});
  const double res2 = n.ff - 2 * theta.dot(n.h) + theta.dot(n.G * theta);
  fit.relative_residual = n.ff > 0 ? std::sqrt(std::max(0.0, res2) / n.ff) : 0;
  fit.rows = 3 * a.natoms() * s.frames;
  return fit;
}

Body build_tdep_body(const AtomSet& atoms, const TdepFit& fit, double temperature) {
  atoms.validate();
  const std::size_t N = atoms.natoms();
  Body b;
  b.units = atoms.units;
  b.dimension = 3;
  b.box = atoms.box;
  b.potential = atoms.potential;
  b.embedded = true;  // linear force-constant bonds, no nonlinear pair family
  b.temperature = temperature;
  b.kind = "atomistic";
  b.horizon = fit.cutoff;
  b.x = atoms.mean;
  b.mass = atoms.mass;
  b.species = atoms.species;
  const double V = std::abs(atoms.box.h().determinant()) / static_cast<double>(N);
  b.volume.assign(N, V);
  const std::size_t nr = fit.R.size();
  b.family_offsets.resize(N + 1);
  for (std::size_t i = 0; i <= N; ++i) b.family_offsets[i] = static_cast<std::int64_t>(i * nr);
  b.family.resize(N * nr);
  b.offsets = b.family_offsets;
  b.partner.resize(N * nr);
  b.zeta.resize(3 * N * nr);
  b.family_of_bond.assign(N * nr, -1);
  b.f0.assign(3 * N * nr, 0.0);
  b.C.resize(9 * N * nr);
  for (std::size_t i = 0; i < N; ++i) {
    Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Si(&atoms.covariance[9 * i]);
    for (std::size_t r = 0; r < nr; ++r) {
      const std::size_t k = i * nr + r;
      const auto j = static_cast<std::size_t>(fit.partner[r][i]);
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Sj(&atoms.covariance[9 * j]);
      const Eigen::Vector3d& d = fit.vec[r][i];
      b.family[k] = FamilyBond{
          d, atoms.species[i], atoms.species[j], sym_to6(Si + Sj), 1.0 / V, 1.0, static_cast<std::int32_t>(j)};
      b.partner[k] = static_cast<std::int32_t>(j);
      const Eigen::Matrix3d Cs = -0.5 * (fit.Phi[r] + fit.Phi[r].transpose()) / (V * V);
      for (int p = 0; p < 3; ++p) {
        b.zeta[3 * k + static_cast<std::size_t>(p)] = d[p];
        for (int q = 0; q < 3; ++q) b.C[9 * k + static_cast<std::size_t>(3 * p + q)] = Cs(p, q);
      }
    }
  }
  std::ostringstream h;
  h << "cg-body: tdep body of " << N << " atoms, " << b.nbonds() << " bonds, effective force constants within "
    << fit.cutoff << " (" << fit.orbits.size() << " orbits, " << fit.symmetry_operations
    << " point operations, relative force residual " << fit.relative_residual << "), T = " << temperature;
  b.history.push_back(h.str());
  return b;
}

}  // namespace cg::body

namespace cg::body {
void write_force_constants(const std::filesystem::path& body_h5, const TdepFit& fit, const ForceSamples& s) {
  h5::File f = h5::File::open_rw(body_h5);
  const UnitSystem& u = units(s.atoms.units);
  const std::string Lu = u.unit(Dim::length);
  const std::string Ku = u.unit(Dim::energy).empty() ? "" : u.unit(Dim::energy) + " " + Lu + "-2";
  const h5::Group g = f.root().create("force_constants");
  g.set_attr("model", std::string("tdep"));
  g.set_attr("cutoff", fit.cutoff);
  g.set_attr("relative_residual", fit.relative_residual);
  g.set_attr("frames", static_cast<std::int64_t>(s.frames));
  g.set_attr("symmetry_operations", static_cast<std::int64_t>(fit.symmetry_operations));
  g.set_attr("forces", std::string(s.forces_from_trajectory ? "trajectory" : "potential"));
  g.set_attr("stress_source", s.stress_source);
  g.write("stress", std::vector<double>(s.stress.data(), s.stress.data() + 9), {3, 3},
          u.unit(Dim::energy).empty() ? "" : u.unit(Dim::energy) + " " + Lu + "-3");
  const auto n = static_cast<hsize_t>(fit.R.size()), no = static_cast<hsize_t>(fit.orbits.size());
  std::vector<double> R, Phi, oR, oPhi;
  std::vector<std::int64_t> size, par;
  for (std::size_t r = 0; r < fit.R.size(); ++r)
    for (int a = 0; a < 3; ++a) {
      R.push_back(fit.R[r][a]);
      for (int b = 0; b < 3; ++b) Phi.push_back(fit.Phi[r](a, b));
    }
  for (const auto& o : fit.orbits) {
    for (int a = 0; a < 3; ++a) {
      oR.push_back(o.R[a]);
      for (int b = 0; b < 3; ++b) oPhi.push_back(o.Phi(a, b));
    }
    size.push_back(o.size);
    par.push_back(o.parameters);
  }
  g.write("R", R, {n, 3}, Lu);
  g.write("Phi", Phi, {n, 3, 3}, Ku);
  g.write("orbit_R", oR, {no, 3}, Lu);
  g.write("orbit_Phi", oPhi, {no, 3, 3}, Ku);
  g.write("orbit_size", size, {no});
  g.write("orbit_parameters", par, {no});
}
}  // namespace cg::body
