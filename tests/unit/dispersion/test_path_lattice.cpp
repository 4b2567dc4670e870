// Brillouin-zone paths, lattice finding and the Smith cell grid (cg::dispersion).
#include <fftw3.h>
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>

#include "cg/core/error.hpp"
#include "cg/dispersion/lattice.hpp"
#include "cg/dispersion/path.hpp"

using namespace cg;
using namespace cg::dispersion;
using V3 = Eigen::Vector3d;
constexpr double kTwoPi = 2 * std::numbers::pi;

namespace {
// Conventional cubic cells n^3 of side a with a basis (fractional), in a periodic box.
std::vector<double> crystal(double a, int n, const std::vector<V3>& basis, double jitter = 0, unsigned seed = 1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> x;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (const auto& b : basis) {
          const V3 p = a * (V3(i, j, k) + b);
          for (int c = 0; c < 3; ++c) x.push_back(p[c] + jitter * g(rng));
        }
  return x;
}
const std::vector<V3> kFcc = {V3(0, 0, 0), V3(0.5, 0.5, 0), V3(0.5, 0, 0.5), V3(0, 0.5, 0.5)};

LatticeInput input(const std::vector<double>& x, double L, std::vector<int> cls, double tol) {
  LatticeInput in;
  in.box.len = {L, L, L};
  in.x = &x;
  in.cls = std::move(cls);
  in.mass.assign(in.cls.size(), 1.0);
  in.tol = tol;
  in.where = "test";
  return in;
}
}  // namespace

// Named fcc points (2 pi/a units) and k as the cumulative Cartesian length; a '|' break does not
// advance k; n points shared by length with both ends of every segment (exact arithmetic).
TEST(dispersion_Path, FccPointsLengthsAndSampling) {
  PathSpec s;
  s.lattice = "fcc";
  s.a = 2.0;
  const BrillouinPath p(s);
  ASSERT_EQ(p.segments().size(), 10u);
  const double u = kTwoPi / 2.0;
  EXPECT_NEAR((p.segments()[0].qb - V3(u, 0, 0)).norm(), 0, 1e-15);              // X
  EXPECT_NEAR(p.segments()[1].length(), 0.5 * u, 1e-15);                         // X-W
  EXPECT_NEAR(p.segments()[3].length(), std::sqrt(2 * 0.75 * 0.75) * u, 1e-14);  // K-G
  EXPECT_TRUE(p.segments()[9].new_line);                                         // |U-X
  EXPECT_NEAR(p.segments()[9].k0, p.segments()[8].k0 + p.segments()[8].length(), 1e-14);
  const auto pts = p.sample(200);
  ASSERT_EQ(pts.size(), 200u);
  EXPECT_EQ(pts.front().label, "G");
  EXPECT_EQ(pts.back().label, "X");
  EXPECT_NEAR(pts.back().k, p.length(), 1e-12);
  for (std::size_t i = 1; i < pts.size(); ++i) EXPECT_GE(pts[i].k, pts[i - 1].k - 1e-14);
  const auto ticks = p.ticks();
  EXPECT_EQ(ticks[9].first, "K|U");
  // Reduced coordinates of the path's cell (the conventional cube): K = (3/4, 3/4, 0).
  EXPECT_NEAR((p.reduced(p.segments()[2].qb) - V3(0.75, 0.75, 0)).norm(), 0, 1e-14);
}

// Points commensurate with a 4x4x4 box on G-X: q = (m/4) 2 pi/a, m = 0..4.
TEST(dispersion_Path, CommensuratePoints) {
  PathSpec s;
  s.lattice = "fcc";
  s.a = 1.5;
  s.path = "G-X|G-L";
  const BrillouinPath p(s);
  const Eigen::Matrix3d H = 4 * 1.5 * Eigen::Matrix3d::Identity();
  const auto pts = p.commensurate(H, 3);
  int on_gx = 0;
  for (const auto& k : pts) {
    const V3 n = H.transpose() * k.q / kTwoPi;
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(n[j], std::round(n[j]), 1e-9);
    if (k.segment == 0) ++on_gx;
  }
  EXPECT_EQ(on_gx, 5);
  EXPECT_EQ(pts.size(), 5u + 3u);  // G-L: (m/4)(1,1,1) for m = 0, 1, 2 (L = 1/2 included)
}

TEST(dispersion_Path, BadInput) {
  PathSpec s;
  s.lattice = "hcp";
  s.a = 1;
  EXPECT_THROW(BrillouinPath{s}, UsageError);
  s.lattice = "fcc";
  s.a = -1;
  EXPECT_THROW(BrillouinPath{s}, UsageError);
  s.a = 1;
  s.path = "G-Q";
  EXPECT_THROW(BrillouinPath{s}, UsageError);
  s.path = "G-G";
  EXPECT_THROW(BrillouinPath{s}, UsageError);
  s.path = "";
  s.points["Z"] = V3(std::nan(""), 0, 0);
  EXPECT_THROW(BrillouinPath{s}, UsageError);
  s.points.clear();
  EXPECT_THROW(BrillouinPath(s).sample(5), UsageError);  // fewer than 2 points per segment
}

// fcc in conventional cells: the lattice found is the primitive one (volume a^3/4, one site,
// nearest-neighbour vectors), for exact positions and for positions with 1% noise.
TEST(dispersion_Lattice, FccPrimitiveFromConventionalCells) {
  const double a = 1.7;
  for (double jitter : {0.0, 0.01 * a}) {
    const auto x = crystal(a, 3, kFcc, jitter);
    const auto in = input(x, 3 * a, std::vector<int>(x.size() / 3, 1), jitter > 0 ? 0.1 * a : 1e-6 * a);
    const LatticeMap m = find_lattice(in);
    EXPECT_EQ(m.crystal.nbasis(), 1u);
    EXPECT_EQ(m.ncells(), 108u);
    EXPECT_NEAR(m.crystal.cell_measure(), a * a * a / 4, 1e-12 * a * a * a);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(m.crystal.cell.col(j).norm(), a / std::sqrt(2.0), 1e-12 * a);
    // every point sits on its site
    for (std::size_t i = 0; i < in.cls.size(); ++i) {
      V3 site = m.crystal.tau[0] + m.crystal.cell * m.cell[i].cast<double>();
      V3 d = in.box.minimum_image(V3(x[3 * i], x[3 * i + 1], x[3 * i + 2]) - site);
      EXPECT_LT(d.norm(), jitter > 0 ? 6 * jitter : 1e-9);
    }
  }
}

// Two species (rock salt from two fcc sublattices): 2 sites per primitive cell; the classes
// keep them apart. A vacancy is refused with a message.
TEST(dispersion_Lattice, TwoSpeciesAndVacancy) {
  const double a = 2.0;
  std::vector<V3> basis = kFcc;
  for (const auto& b : kFcc) basis.push_back(b + V3(0.5, 0, 0));
  const auto x = crystal(a, 2, basis);
  std::vector<int> cls;
  for (int c = 0; c < 8; ++c)
    for (int b = 0; b < 8; ++b) cls.push_back(b < 4 ? 1 : 2);
  const LatticeMap m = find_lattice(input(x, 2 * a, cls, 1e-6));
  EXPECT_EQ(m.crystal.nbasis(), 2u);
  EXPECT_NEAR(m.crystal.cell_measure(), a * a * a / 4, 1e-12);
  auto y = x;
  y.resize(y.size() - 3);  // remove one atom
  cls.pop_back();
  try {
    find_lattice(input(y, 2 * a, cls, 1e-6));
    ADD_FAILURE() << "a crystal with a vacancy was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("test:"), std::string::npos) << e.what();
  }
}

// Smith normal form: U M V = D with unimodular U, V, for supercells of fcc and random matrices.
TEST(dispersion_Lattice, SmithNormalForm) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> u(-4, 4);
  std::vector<Eigen::Matrix3i> Ms;
  Eigen::Matrix3i f;
  f << -4, 4, 4, 4, -4, 4, 4, 4, -4;  // 4x4x4 cubic box on fcc primitive vectors
  Ms.push_back(f);
  for (int t = 0; t < 50; ++t) {
    Eigen::Matrix3i M;
    for (int i = 0; i < 9; ++i) M(i / 3, i % 3) = u(rng);
    if (M.cast<double>().determinant() != 0) Ms.push_back(M);
  }
  for (const auto& M : Ms) {
    const SmithForm s = smith_normal_form(M);
    Eigen::Matrix3i D = Eigen::Matrix3i::Zero();
    for (int j = 0; j < 3; ++j) D(j, j) = s.d[static_cast<std::size_t>(j)];
    EXPECT_EQ(s.U * M * s.V, D);
    EXPECT_EQ(std::abs(s.U.cast<double>().determinant()), 1.0);
    EXPECT_EQ(std::abs(s.V.cast<double>().determinant()), 1.0);
    EXPECT_EQ(static_cast<double>(s.d[0]) * s.d[1] * s.d[2], std::abs(M.cast<double>().determinant()));
  }
}

// One FFT of the Smith grid equals the direct lattice sum sum_R f(R) e^{-i q.R} at every
// commensurate q (fcc primitive cells in a 3x3x3 cubic box, random field), 1e-12.
TEST(dispersion_Lattice, CellGridFftEqualsDirectSum) {
  const double a = 1.3;
  const auto x = crystal(a, 3, kFcc);
  const LatticeMap m = find_lattice(input(x, 3 * a, std::vector<int>(x.size() / 3, 1), 1e-6));
  const CellGrid grid(m);
  ASSERT_EQ(grid.size(), m.ncells());
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> field(m.cell.size());
  for (auto& v : field) v = g(rng);
  fftw_complex* buf = fftw_alloc_complex(grid.size());
  const auto sh = grid.shape();
  fftw_plan plan = fftw_plan_dft_3d(sh[0], sh[1], sh[2], buf, buf, FFTW_FORWARD, FFTW_ESTIMATE);
  for (std::size_t i = 0; i < field.size(); ++i) {
    buf[grid.index(m.cell[i])][0] = field[i];
    buf[grid.index(m.cell[i])][1] = 0;
  }
  fftw_execute(plan);
  int tested = 0;
  const Eigen::Matrix3d recip = kTwoPi / (3 * a) * Eigen::Matrix3d::Identity();
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j)
      for (int k = 0; k <= 3; ++k) {
        const V3 q = recip * V3(i, j, k);
        std::size_t idx = 0;
        ASSERT_TRUE(grid.frequency(q, idx));
        std::complex<double> direct = 0;
        for (std::size_t p = 0; p < field.size(); ++p)
          direct += field[p] * std::polar(1.0, -q.dot(m.crystal.cell * m.cell[p].cast<double>()));
        EXPECT_NEAR(std::abs(direct - std::complex<double>(buf[idx][0], buf[idx][1])), 0, 1e-12 * field.size());
        ++tested;
      }
  EXPECT_GT(tested, 100);
  std::size_t idx = 0;
  EXPECT_FALSE(grid.frequency(recip * V3(0.5, 0, 0), idx));  // not commensurate
  fftw_destroy_plan(plan);
  fftw_free(buf);
}

// User points: reduced coordinates of a given cell and Cartesian [1/L] give the same q.
TEST(dispersion_Path, UserPointsReducedAndCartesian) {
  PathSpec r;
  r.lattice = "custom";
  r.path = "O-A";
  r.cell << 2.0, 0.5, 0.0,  //
      0.0, 3.0, 0.0,        //
      0.0, 0.0, 1.5;        // columns a1 = (2,0,0), a2 = (0.5,3,0), a3 = (0,0,1.5)
  r.points["O"] = V3::Zero();
  r.points["A"] = V3(0.5, 0.25, -0.1);
  const BrillouinPath pr(r);
  const V3 q = kTwoPi * r.cell.inverse().transpose() * r.points["A"];
  PathSpec c = r;
  c.coordinates = "cartesian";
  c.points["A"] = q;
  const BrillouinPath pc(c);
  EXPECT_NEAR((pr.segments()[0].qb - q).norm(), 0, 1e-14);
  EXPECT_NEAR((pc.segments()[0].qb - q).norm(), 0, 1e-14);
  EXPECT_NEAR((pr.reduced(q) - r.points["A"]).norm(), 0, 1e-14);
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(r.cell.col(j).dot(q), kTwoPi * r.points["A"][j], 1e-13);  // a_j . q = 2 pi kr_j
}
