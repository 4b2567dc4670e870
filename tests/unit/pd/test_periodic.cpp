// Periodic bodies in the bond loops: the shifted form (each bond's image fixed at the reference,
// Bonds::image) against the minimum image per bond, and a periodic body against the same block
// replicated 3 x 3 x 3 without periodicity.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pd_util.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::simulate;

namespace {

constexpr double a = 1.0, delta = 3.0001;
constexpr int nx = 9, ny = 8, nz = 7;  // every length > 2 delta

std::unique_ptr<Model> model(const std::string& name) {
  Failure f;
  f.s00 = 0.004;
  f.alpha = 0.25;
  if (name == "pmb") return make_pmb(1.0, delta, f);
  if (name == "lps") return make_lps(1.0, 0.6, delta, f);
  return make_table({{-1.0, 0.0, 0.01, 1.0}}, {{-1.2, 0.0, 0.011, 0.9}}, delta, f);
}

// Displacement of the periodic block's node with id (1-based, block order), 1% of the spacing,
// larger near the box faces so that bonds across them are stretched and compressed.
std::array<double, 3> displacement(std::int64_t id) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(id) * 7919u + 3u);
  std::uniform_real_distribution<double> u(-0.01 * a, 0.01 * a);
  return {u(rng), u(rng), u(rng)};
}

struct Result {
  std::vector<double> force;
  double energy = 0;
  std::vector<std::uint8_t> broken;
  std::size_t images = 0, shifted_rows = 0;
};

Result periodic_run(const std::string& name, bool images) {
  use_bond_images(images);
  Options o;
  o.dt = 0.01;
  auto s = simulate(block(nx, ny, nz, a, 1.0, true, "lj"), model(name), o);
  use_bond_images(true);
  for (std::size_t i = 0; i < s->size(); ++i) {
    const auto u = displacement(s->body().id[i]);
    for (std::size_t c = 0; c < 3; ++c) s->x()[3 * i + c] = s->body().x[3 * i + c] + u[c];
  }
  Result r;
  s->compute_forces_only();
  r.force = s->force_density();
  r.energy = s->thermo().potential;
  r.images = s->bonds().image.size();
  for (auto v : s->bonds().row_shifted) r.shifted_rows += v;
  // Stretch the bonds across the x faces beyond s00: bonds break in shifted rows.
  for (std::size_t i = 0; i < s->size(); ++i)
    if (s->body().x[3 * i] < 1.0) s->x()[3 * i] -= 0.05 * a;
  s->setup();
  s->step();
  r.broken = s->bonds().broken_flags();
  return r;
}

}  // namespace

// The shifted form subtracts exactly the n L the minimum image rounds to (n in {-1, 0, 1}, so n L
// is exact) while no bond's image changes; the loops compile differently (rows without a shifted
// bond run the non-periodic loop, contractions into FMAs differ), so forces and energies agree to
// round-off: 1e-13 of the largest force and of the energy. The same bonds break.
TEST(pdPeriodic, ShiftedEqualsMinimumImage) {
  for (const std::string name : {"pmb", "lps", "table"}) {
    const Result ref = periodic_run(name, false), r = periodic_run(name, true);
    EXPECT_EQ(ref.images, 0u) << name;
    ASSERT_GT(r.images, 0u) << name << ": the shifted form was not used";
    EXPECT_GT(r.shifted_rows, 0u) << name;
    EXPECT_LT(r.shifted_rows, static_cast<std::size_t>(nx * ny * nz)) << name << ": some rows should need no shift";
    ASSERT_EQ(r.force.size(), ref.force.size());
    double fmax = 0, err = 0;
    for (std::size_t k = 0; k < r.force.size(); ++k) {
      fmax = std::max(fmax, std::abs(ref.force[k]));
      err = std::max(err, std::abs(r.force[k] - ref.force[k]));
    }
    ASSERT_GT(fmax, 0.0) << name;
    EXPECT_LE(err, 1e-13 * fmax) << name << ": max |f_shifted - f_minimum_image| = " << err << ", max |f| = " << fmax;
    EXPECT_NEAR(r.energy, ref.energy, 1e-13 * std::abs(ref.energy)) << name;
    std::size_t nb = 0;
    for (auto x : r.broken) nb += x;
    EXPECT_GT(nb, 0u) << name << ": no bond broke (the check would be empty)";
    EXPECT_EQ(r.broken, ref.broken) << name;
  }
}

// A periodic block's forces equal those of the central copy of the same block replicated
// 3 x 3 x 3 without periodicity (same displacements in every copy): each central node sees the
// same neighbours at the same vectors, and for LPS their dilatations too (2 delta < the block).
// Tolerance 1e-12 of the largest force: only the summation order differs.
TEST(pdPeriodic, EqualsReplicatedBlock) {
  for (const std::string name : {"pmb", "lps"}) {
    Options o;
    o.dt = 0.01;
    auto p = simulate(block(nx, ny, nz, a, 1.0, true, "lj"), model(name), o);
    auto rep = simulate(block(3 * nx, 3 * ny, 3 * nz, a, 1.0, false, "lj"), model(name), o);
    ASSERT_GT(p->bonds().image.size(), 0u);
    for (std::size_t i = 0; i < p->size(); ++i) {
      const auto u = displacement(p->body().id[i]);
      for (std::size_t c = 0; c < 3; ++c) p->x()[3 * i + c] = p->body().x[3 * i + c] + u[c];
    }
    // Replica node (I, J, K) is periodic node (I mod nx, J mod ny, K mod nz).
    std::vector<std::int64_t> of(rep->size());
    std::vector<bool> central(rep->size());
    for (std::size_t i = 0; i < rep->size(); ++i) {
      const std::int64_t q = rep->body().id[i] - 1;
      const std::int64_t I = q % (3 * nx), J = (q / (3 * nx)) % (3 * ny), K = q / (9 * nx * ny);
      of[i] = 1 + I % nx + nx * (J % ny + ny * (K % nz));
      central[i] = I / nx == 1 && J / ny == 1 && K / nz == 1;
      const auto u = displacement(of[i]);
      for (std::size_t c = 0; c < 3; ++c) rep->x()[3 * i + c] = rep->body().x[3 * i + c] + u[c];
    }
    p->compute_forces_only();
    rep->compute_forces_only();
    std::vector<std::size_t> index(p->size() + 1);
    for (std::size_t i = 0; i < p->size(); ++i) index[static_cast<std::size_t>(p->body().id[i])] = i;
    double fmax = 0, err = 0;
    std::size_t compared = 0;
    for (std::size_t i = 0; i < rep->size(); ++i) {
      if (!central[i]) continue;
      const std::size_t k = index[static_cast<std::size_t>(of[i])];
      for (std::size_t c = 0; c < 3; ++c) {
        fmax = std::max(fmax, std::abs(p->force_density()[3 * k + c]));
        err = std::max(err, std::abs(p->force_density()[3 * k + c] - rep->force_density()[3 * i + c]));
      }
      ++compared;
    }
    EXPECT_EQ(compared, p->size()) << name;
    ASSERT_GT(fmax, 0.0) << name;
    EXPECT_LE(err, 1e-12 * fmax) << name << ": max |f_periodic - f_replicated| = " << err << ", max |f| = " << fmax;
  }
}

// The bond search writes each bond's image code itself (no second pass over the bonds): the codes
// equal n = round((x0_i - x0_j) / L) per periodic axis, computed here with libm's std::round from
// the reference positions, on a block periodic along every axis and one periodic along x and z
// only; row_shifted marks exactly the rows holding a bond with n != 0; a Simulation (which
// reorders the nodes before building its bonds) has the same codes for its own body.
namespace {
struct ImageCheck {
  std::size_t bonds = 0, shifted = 0, mismatched = 0, rows_wrong = 0;
};
ImageCheck check_images(const Bonds& bo, const Body& b) {
  const Periodicity per = periodicity(b.box);
  ImageCheck r;
  if (bo.image.size() != bo.size() || bo.row_shifted.size() != bo.nodes()) return r;
  r.bonds = bo.size();
  for (std::size_t i = 0; i < bo.nodes(); ++i) {
    bool row = false;
    for (auto k = static_cast<std::size_t>(bo.offsets[i]); k < static_cast<std::size_t>(bo.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(bo.partner[k]);
      int code = 0;
      for (std::size_t c = 0; c < 3; ++c) {
        const double n = per.p[c] ? std::round((b.x[3 * i + c] - b.x[3 * j + c]) / per.len[c]) : 0.0;
        code |= (static_cast<int>(n) + 1) << (2 * c);
      }
      r.mismatched += bo.image[k] != code;
      row = row || code != kNoShift;
      r.shifted += code != kNoShift;
    }
    r.rows_wrong += (bo.row_shifted[i] != 0) != row;
  }
  return r;
}
}  // namespace

TEST(pdPeriodic, SearchWritesImageCodes) {
  for (const bool all_axes : {true, false}) {
    auto b = block(nx, ny, nz, a, 1.0, true, "lj");
    if (!all_axes) b.box.periodic = {true, false, true};
    Options o;
    o.dt = 0.01;
    auto s = simulate(b, model("pmb"), o);
    for (const auto& [bo, body] : {std::pair<Bonds, Body>{build_bonds(b, delta), b}, {s->bonds(), s->body()}}) {
      const ImageCheck r = check_images(bo, body);
      ASSERT_EQ(r.bonds, bo.size()) << all_axes << ": no image codes";
      EXPECT_EQ(r.mismatched, 0u) << all_axes;
      EXPECT_EQ(r.rows_wrong, 0u) << all_axes;
      EXPECT_GT(r.shifted, 0u) << all_axes;
    }
  }
  // Without images (the minimum image per bond) the search sets none.
  use_bond_images(false);
  const Bonds none = build_bonds(block(nx, ny, nz, a, 1.0, true, "lj"), delta);
  use_bond_images(true);
  EXPECT_TRUE(none.image.empty());
  EXPECT_TRUE(none.row_shifted.empty());
}

// The bond search against every pair (O(n^2)) with the minimum image from libm's std::round, on
// jittered periodic blocks: one large enough that each stencil run's image is known (cells of
// delta / 2, at least 5 per axis: bonds take their run's image and vector (x_i - x_j) - n L), one
// whose short z axis the stencil covers whole (the minimum image per candidate). The same
// bonds, partners ascending, r0 bitwise equal to |x_i - x_j - n L|, and the same image codes.
TEST(pdPeriodic, SearchEqualsEveryPair) {
  for (const int nzz : {10, 7}) {
    Body b = block(12, 11, nzz, a, 1.0, true, "lj");
    std::mt19937_64 rng(17);
    std::uniform_real_distribution<double> u(-0.2 * a, 0.2 * a);
    for (auto& x : b.x) x += u(rng);
    const Periodicity per = periodicity(b.box);
    const Bonds bo = build_bonds(b, delta);
    ASSERT_EQ(bo.image.size(), bo.size()) << nzz;
    std::size_t k = 0, wrong_r0 = 0, wrong_code = 0, shifted = 0;
    bool same_pairs = true;
    for (std::size_t i = 0; i < b.nodes(); ++i)
      for (std::size_t j = i + 1; j < b.nodes(); ++j) {
        double d[3];
        int code = 0;
        for (std::size_t c = 0; c < 3; ++c) {
          d[c] = b.x[3 * i + c] - b.x[3 * j + c];
          const double n = std::round(d[c] / per.len[c]);
          d[c] -= per.len[c] * n;
          code |= (static_cast<int>(n) + 1) << (2 * c);
        }
        const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if (r2 > delta * delta) continue;
        if (k >= static_cast<std::size_t>(bo.offsets[i + 1]) || k < static_cast<std::size_t>(bo.offsets[i]) ||
            bo.partner[k] != static_cast<std::int32_t>(j)) {
          same_pairs = false;
          break;
        }
        wrong_r0 += bo.length(k) != std::sqrt(r2);
        wrong_code += bo.image[k] != code;
        shifted += code != kNoShift;
        ++k;
      }
    ASSERT_TRUE(same_pairs) << nzz << ": the bonds differ from the pairs within the horizon (at bond " << k << ")";
    EXPECT_EQ(k, bo.size()) << nzz;
    EXPECT_EQ(wrong_r0, 0u) << nzz;
    EXPECT_EQ(wrong_code, 0u) << nzz;
    EXPECT_GT(shifted, 1000u) << nzz;
  }
}
