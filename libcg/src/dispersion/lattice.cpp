#include "cg/dispersion/lattice.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::dispersion {
namespace {
using V3 = Eigen::Vector3d;

double measure(const Eigen::Matrix3d& h, int dim) {
  if (dim == 1) return h.col(0).norm();
  if (dim == 2) return h.col(0).cross(h.col(1)).norm();
  return std::abs(h.determinant());
}

// Points binned by fractional coordinates of the box (periodic along the first `dim` axes),
// for "which point of class c lies within tol of y".
class SpatialHash {
 public:
  SpatialHash(const LatticeInput& in) : in_(in), box_(in.box) {
    for (int j = 0; j < 3; ++j) box_.periodic[j] = j < in.dimension && in.box.periodic[j];
    const std::size_t N = in.cls.size();
    const Eigen::Matrix3d H = box_.h();
    const double vol = std::abs(H.determinant());
    const double cap = std::ceil(std::pow(4.0 * static_cast<double>(N), 1.0 / in.dimension));
    for (int j = 0; j < 3; ++j) {
      const double plane = vol / H.col((j + 1) % 3).cross(H.col((j + 2) % 3)).norm();
      nb_[j] = j < in.dimension ? static_cast<int>(std::clamp(std::floor(plane / (2 * in.tol)), 1.0, cap)) : 1;
    }
    std::vector<std::size_t> bin(N);
    start_.assign(static_cast<std::size_t>(nb_[0]) * nb_[1] * nb_[2] + 1, 0);
    for (std::size_t i = 0; i < N; ++i) {
      bin[i] = flat(bins(point(i)));
      ++start_[bin[i] + 1];
    }
    for (std::size_t b = 0; b + 1 < start_.size(); ++b) start_[b + 1] += start_[b];
    items_.resize(N);
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < N; ++i) items_[fill[bin[i]]++] = i;
  }
  V3 point(std::size_t i) const { return V3((*in_.x)[3 * i], (*in_.x)[3 * i + 1], (*in_.x)[3 * i + 2]); }
  V3 image(const V3& d) const { return box_.minimum_image(d); }
  // The point of class c within tol (times `widen`) of y, or -1.
  long find(const V3& y, int c, double widen = 1) const {
    const auto b = bins(y);
    int lo[3], hi[3];
    for (int j = 0; j < 3; ++j) {
      lo[j] = nb_[j] >= 3 ? b[j] - 1 : 0;
      hi[j] = nb_[j] >= 3 ? b[j] + 1 : nb_[j] - 1;
      if (!box_.periodic[j]) lo[j] = std::max(lo[j], 0), hi[j] = std::min(hi[j], nb_[j] - 1);
    }
    for (int i0 = lo[0]; i0 <= hi[0]; ++i0)
      for (int i1 = lo[1]; i1 <= hi[1]; ++i1)
        for (int i2 = lo[2]; i2 <= hi[2]; ++i2) {
          const std::size_t f = flat({wrap(i0, 0), wrap(i1, 1), wrap(i2, 2)});
          for (std::size_t e = start_[f]; e < start_[f + 1]; ++e) {
            const std::size_t p = items_[e];
            if (in_.cls[p] == c && image(y - point(p)).norm() < widen * in_.tol) return static_cast<long>(p);
          }
        }
    return -1;
  }
  // When x_i + t lands on a point of the same class for every i: the mean matched displacement
  // (noise-free for a periodic set: over each cycle of the induced permutation the displacements
  // add up to a box vector), else nothing.
  std::optional<V3> valid(const V3& t) const {
    V3 sum = V3::Zero();
    for (std::size_t i = 0; i < in_.cls.size(); ++i) {
      const long j = find(point(i) + t, in_.cls[i]);
      if (j < 0) return std::nullopt;
      sum += t + image(point(static_cast<std::size_t>(j)) - point(i) - t);
    }
    return sum / static_cast<double>(in_.cls.size());
  }

 private:
  int wrap(int i, int j) const { return ((i % nb_[j]) + nb_[j]) % nb_[j]; }
  std::array<int, 3> bins(const V3& y) const {
    const V3 s = box_.to_fractional(y);
    std::array<int, 3> b{};
    for (int j = 0; j < 3; ++j) {
      double f = s[j];
      if (box_.periodic[j]) f -= std::floor(f);
      b[j] = std::clamp(static_cast<int>(std::floor(f * nb_[j])), 0, nb_[j] - 1);
    }
    return b;
  }
  std::size_t flat(const std::array<int, 3>& b) const {
    return (static_cast<std::size_t>(b[0]) * nb_[1] + b[1]) * nb_[2] + b[2];
  }
  const LatticeInput& in_;
  Box box_;
  std::array<int, 3> nb_{1, 1, 1};
  std::vector<std::size_t> start_, items_;
};

void check_input(const LatticeInput& in) {
  const std::size_t N = in.cls.size();
  if (!in.x || in.x->size() != 3 * N || in.mass.size() != N)
    throw Error(in.where + ": internal error: inconsistent lattice input sizes");
  if (N == 0) throw Error(in.where + ": no points");
  for (double v : *in.x)
    if (!std::isfinite(v)) throw Error(in.where + ": non-finite position");
  for (int j = 0; j < in.dimension; ++j)
    if (!in.box.periodic[j])
      throw Error(in.where + ": the box is not periodic along axis " + std::string(1, "xyz"[j]) +
                  "; dispersion needs a crystal periodic along its " + std::to_string(in.dimension) + " dimension(s)");
  if (!(in.tol > 0)) throw Error(in.where + ": internal error: lattice tolerance must be positive");
}

// Successive minima of the valid translations: a basis of the translation lattice.
std::vector<V3> translation_basis(const LatticeInput& in, const SpatialHash& hash) {
  const std::size_t N = in.cls.size();
  std::map<int, std::size_t> count;
  for (int c : in.cls) ++count[c];
  int c0 = in.cls[0];
  for (const auto& [c, n] : count)
    if (n < count[c0]) c0 = c;
  std::size_t p0 = 0;
  while (in.cls[p0] != c0) ++p0;
  const Eigen::Matrix3d H = in.box.h();
  std::vector<V3> cand;
  const int d = in.dimension;
  for (std::size_t j = 0; j < N; ++j) {
    if (in.cls[j] != c0) continue;
    const V3 base = hash.image(hash.point(j) - hash.point(p0));
    for (int l0 = -1; l0 <= 1; ++l0)
      for (int l1 = (d > 1 ? -1 : 0); l1 <= (d > 1 ? 1 : 0); ++l1)
        for (int l2 = (d > 2 ? -1 : 0); l2 <= (d > 2 ? 1 : 0); ++l2) {
          const V3 t = base + H * V3(l0, l1, l2);
          if (t.norm() > in.tol) cand.push_back(t);
        }
  }
  std::stable_sort(cand.begin(), cand.end(),
                   [](const V3& a, const V3& b) { return a.squaredNorm() < b.squaredNorm(); });
  std::vector<V3> basis, ortho;
  for (const V3& t : cand) {
    // Independent of those found: its part orthogonal to their span exceeds the noise (2 tol).
    V3 r = t;
    for (const V3& q : ortho) r -= q.dot(r) * q;
    if (r.norm() <= 2 * in.tol) continue;
    const auto refined = hash.valid(t);
    if (!refined) continue;
    basis.push_back(*refined);
    ortho.push_back(r.normalized());
    if (static_cast<int>(basis.size()) == d) break;
  }
  if (static_cast<int>(basis.size()) != d)
    throw Error(in.where + ": internal error: the box vectors are not valid translations (inconsistent periodic box)");
  return basis;
}
// Sites and cells by walking the lattice translations from point to matched point (local
// matches only, so a long-wave drift of noisy positions does not matter): every orbit of the
// translations is one basis site, a step along p_k adds e_k to the cell. Returns per site the
// mean position tau_b and the number of points.
void walk_sites(const LatticeInput& in, const SpatialHash& hash, const Eigen::Matrix3d& P, LatticeMap& map,
                std::vector<V3>& tau_sum, std::vector<std::size_t>& nsite) {
  const int d = in.dimension;
  const std::size_t N = in.cls.size();
  std::vector<std::vector<long>> fwd(static_cast<std::size_t>(d), std::vector<long>(N)), back = fwd;
  for (int k = 0; k < d; ++k)
    for (std::size_t i = 0; i < N; ++i) {
      // the exact lattice vector may sit up to one tolerance from the noisy translation validated
      const long j = hash.find(hash.point(i) + P.col(k), in.cls[i], 2.0);
      if (j < 0) throw Error(in.where + ": internal error: a lattice translation lost its match");
      fwd[static_cast<std::size_t>(k)][i] = j;
      back[static_cast<std::size_t>(k)][static_cast<std::size_t>(j)] = static_cast<long>(i);
    }
  map.basis = std::vector<int>(N, -1);
  map.cell = std::vector<Eigen::Vector3i>(N, Eigen::Vector3i::Zero());
  for (std::size_t i0 = 0; i0 < N; ++i0) {
    if (map.basis[i0] >= 0) continue;
    const int b = static_cast<int>(map.representative.size());
    map.representative.push_back(i0);
    const V3 ref = hash.point(i0);
    V3 sum = V3::Zero();
    std::size_t n = 0;
    std::vector<std::size_t> queue{i0};
    map.basis[i0] = b;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const std::size_t i = queue[q];
      sum += hash.image(hash.point(i) - P * map.cell[i].cast<double>() - ref);
      ++n;
      for (int k = 0; k < d; ++k)
        for (int dir : {1, -1}) {
          const auto j = static_cast<std::size_t>((dir > 0 ? fwd : back)[static_cast<std::size_t>(k)][i]);
          if (map.basis[j] >= 0) continue;
          map.basis[j] = b;
          map.cell[j] = map.cell[i];
          map.cell[j][k] += dir;
          queue.push_back(j);
        }
    }
    tau_sum.push_back(ref + sum / static_cast<double>(n));
    nsite.push_back(n);
  }
}
}  // namespace

double Crystal::cell_measure() const { return measure(cell, dimension); }

std::size_t LatticeMap::ncells() const {
  return static_cast<std::size_t>(std::llabs(std::llround(supercell.cast<double>().determinant())));
}

double default_tolerance(const Box& box, int dimension, std::size_t npoints) {
  return 0.15 * std::pow(measure(box.h(), dimension) / static_cast<double>(std::max<std::size_t>(npoints, 1)),
                         1.0 / dimension);
}

LatticeMap find_lattice(const LatticeInput& in) {
  check_input(in);
  const SpatialHash hash(in);
  const auto basis = translation_basis(in, hash);
  const Eigen::Matrix3d H = in.box.h();
  const int d = in.dimension;
  Eigen::Matrix3d P = H;
  for (int j = 0; j < d; ++j) P.col(j) = basis[static_cast<std::size_t>(j)];
  if (P.determinant() < 0) P.col(d - 1) *= -1;
  const Eigen::Matrix3d Mf = P.inverse() * H;
  LatticeMap map;
  map.supercell = Mf.array().round().cast<int>().matrix();
  // The translations carry the positions' noise: snap P to the box (H = P M exactly).
  const Eigen::Matrix3d Pexact = H * map.supercell.cast<double>().inverse();
  if (std::abs(map.supercell.cast<double>().determinant()) < 0.5 || (Pexact - P).norm() > 3 * in.tol)
    throw Error(in.where + ": internal error: the box is not a supercell of the lattice found");
  P = Pexact;
  if (map.ncells() == 1 && in.cls.size() >= 16)
    throw Error(in.where + ": the " + std::to_string(in.cls.size()) +
                " points have no translational symmetry smaller than the box (vacancies, interstitials, disorder, or a "
                "tolerance too small for the noise?)");
  Crystal& cr = map.crystal;
  cr.dimension = d;
  cr.cell = P;
  std::vector<V3> tau_sum;
  std::vector<std::size_t> nsite;
  walk_sites(in, hash, P, map, tau_sum, nsite);
  const std::size_t N = in.cls.size();
  const std::size_t nc = map.ncells();
  for (std::size_t b = 0; b < nsite.size(); ++b) {
    if (nsite[b] != nc)
      throw Error(in.where + ": basis site " + std::to_string(b) + " is occupied " + std::to_string(nsite[b]) +
                  " times in " + std::to_string(nc) +
                  " cells (vacancies, interstitials or atoms that left their sites?)");
    cr.tau.push_back(tau_sum[b]);
    cr.mass.push_back(in.mass[map.representative[b]]);
    cr.species.push_back(in.species.empty() ? 0 : in.species[map.representative[b]]);
  }
  // One point per site: (cell grid index, basis) unique.
  const CellGrid grid(map);
  const std::size_t nb = nsite.size();
  std::vector<char> seen(grid.size() * nb, 0);
  for (std::size_t i = 0; i < N; ++i) {
    char& s = seen[grid.index(map.cell[i]) * nb + static_cast<std::size_t>(map.basis[i])];
    if (s) throw Error(in.where + ": two points sit on one lattice site (point " + std::to_string(i) + ")");
    s = 1;
  }
  return map;
}

LatticeMap box_as_cell(const LatticeInput& in) {
  check_input(in);
  LatticeMap map;
  map.crystal.dimension = in.dimension;
  map.crystal.cell = in.box.h();
  const std::size_t N = in.cls.size();
  for (std::size_t i = 0; i < N; ++i) {
    map.crystal.tau.emplace_back((*in.x)[3 * i], (*in.x)[3 * i + 1], (*in.x)[3 * i + 2]);
    map.crystal.mass.push_back(in.mass[i]);
    map.crystal.species.push_back(in.species.empty() ? 0 : in.species[i]);
    map.basis.push_back(static_cast<int>(i));
    map.cell.push_back(Eigen::Vector3i::Zero());
    map.representative.push_back(i);
  }
  return map;
}

SmithForm smith_normal_form(const Eigen::Matrix3i& M) {
  using L = Eigen::Matrix<long long, 3, 3>;
  L A = M.cast<long long>(), U = L::Identity(), V = L::Identity();
  for (int k = 0; k < 3; ++k) {
    for (;;) {
      int pi = -1, pj = -1;
      for (int i = k; i < 3; ++i)
        for (int j = k; j < 3; ++j)
          if (A(i, j) != 0 && (pi < 0 || std::llabs(A(i, j)) < std::llabs(A(pi, pj)))) pi = i, pj = j;
      if (pi < 0) throw Error("smith_normal_form: singular supercell matrix");
      A.row(k).swap(A.row(pi));
      U.row(k).swap(U.row(pi));
      A.col(k).swap(A.col(pj));
      V.col(k).swap(V.col(pj));
      bool clean = true;
      for (int i = k + 1; i < 3; ++i) {
        const long long q = A(i, k) / A(k, k);
        A.row(i) -= q * A.row(k);
        U.row(i) -= q * U.row(k);
        clean = clean && A(i, k) == 0;
      }
      for (int j = k + 1; j < 3; ++j) {
        const long long q = A(k, j) / A(k, k);
        A.col(j) -= q * A.col(k);
        V.col(j) -= q * V.col(k);
        clean = clean && A(k, j) == 0;
      }
      if (clean) break;
    }
  }
  SmithForm s;
  for (int k = 0; k < 3; ++k) {
    if (A(k, k) < 0) {
      A.row(k) *= -1;
      U.row(k) *= -1;
    }
    s.d[static_cast<std::size_t>(k)] = static_cast<int>(A(k, k));
  }
  s.U = U.cast<int>();
  s.V = V.cast<int>();
  return s;
}

CellGrid::CellGrid(const LatticeMap& map) : sf_(smith_normal_form(map.supercell)) {
  const Eigen::Matrix3d Uinv = sf_.U.cast<double>().inverse().array().round().matrix();
  w_ = (map.crystal.cell * Uinv).transpose() / (2 * std::numbers::pi);
}

std::size_t CellGrid::index(const Eigen::Vector3i& r) const {
  const Eigen::Matrix<long long, 3, 1> s = sf_.U.cast<long long>() * r.cast<long long>();
  std::size_t idx = 0;
  for (int j = 0; j < 3; ++j) {
    const long long dj = sf_.d[static_cast<std::size_t>(j)];
    idx = idx * static_cast<std::size_t>(dj) + static_cast<std::size_t>(((s[j] % dj) + dj) % dj);
  }
  return idx;
}

bool CellGrid::frequency(const Eigen::Vector3d& q, std::size_t& idx) const {
  const Eigen::Vector3d w = w_ * q;
  idx = 0;
  for (int j = 0; j < 3; ++j) {
    const double dj = sf_.d[static_cast<std::size_t>(j)];
    const double m = w[j] * dj;
    if (std::abs(m - std::round(m)) > 1e-6) return false;
    const long long mi = std::llround(m), di = static_cast<long long>(dj);
    idx = idx * static_cast<std::size_t>(di) + static_cast<std::size_t>(((mi % di) + di) % di);
  }
  return true;
}

}  // namespace cg::dispersion
