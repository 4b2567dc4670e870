// The bond loops compiled for every instruction set (generic x86-64, AVX2, AVX-512; one source,
// libcg/src/pd/bond_kernels.inc) compute the same forces, energies and broken bonds.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <random>

#include "pd_util.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::simulate;

namespace {

constexpr double a = 1.0, delta = 3.0001;

// The block's PMB bonds as body bonds, with random symmetric micromodulus tensors and reference
// forces per entry (so linear_tensor has one class per bond and every tensor component matters).
Body block_with_bonds(unsigned seed) {
  Body b = block(9, 8, 7, a, 1.0, false, "lj");
  const DirectedRows d = directed_rows(build_bonds(b, delta));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  b.offsets = d.offsets;
  b.partner = d.partner;
  const std::size_t nnz = d.partner.size();
  b.zeta.resize(3 * nnz);
  b.f0.resize(3 * nnz);
  b.C.resize(9 * nnz);
  b.family_of_bond.assign(nnz, -1);
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(d.offsets[i]); k < static_cast<std::size_t>(d.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(d.partner[k]);
      Eigen::Vector3d z(b.x[3 * j] - b.x[3 * i], b.x[3 * j + 1] - b.x[3 * i + 1], b.x[3 * j + 2] - b.x[3 * i + 2]);
      const Eigen::Vector3d e = z / z.norm();
      Eigen::Matrix3d C = e * e.transpose() / z.norm(), R;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R(r, c) = u(rng);
      C += 0.5 * (R + R.transpose());
      for (int r = 0; r < 3; ++r) {
        b.zeta[3 * k + static_cast<std::size_t>(r)] = z[r];
        b.f0[3 * k + static_cast<std::size_t>(r)] = 0.01 * u(rng);
        for (int c = 0; c < 3; ++c) b.C[9 * k + static_cast<std::size_t>(3 * r + c)] = C(r, c);
      }
    }
  return b;
}

std::unique_ptr<Model> model(const std::string& name, const Body& b) {
  Failure f;
  f.s00 = 0.004;
  f.alpha = 0.25;
  if (name == "pmb" || name == "pmb_periodic" || name == "pmb_volumes") return make_pmb(1.0, delta, f);
  if (name == "lps") return make_lps(1.0, 0.6, delta, f);
  if (name == "table") return make_table({{-1.0, 0.0, 0.01, 1.0}}, {{-1.2, 0.0, 0.011, 0.9}}, delta, f);
  if (name == "pmb_bond") return make_pmb_per_bond(delta, f, b);
  return make_linear_tensor(f, b);
}

struct Result {
  std::vector<double> force, energy_force;
  double energy = 0;
  std::array<double, 6> stress{};  // the thermo stress: the bonds' virial over the volume
  std::vector<std::uint8_t> broken;
};

// decoded: the bonds' lengths as r0 from the start (a lattice's bonds are built coded,
// Bonds::code), so the kernels that take codes run their r0 form.
Result evaluate(const std::string& name, const std::string& isa, bool decoded = false) {
  use_kernel_isa(isa);
  const bool body_bonds = name == "pmb_bond" || name == "linear_tensor";
  // pmb_periodic: bonds across the faces (the image-shifted rows); pmb_volumes: node volumes
  // from 0.5 to 1.5 a^3 (the partner volume gathered per bond).
  Body b = body_bonds ? block_with_bonds(3) : block(9, 8, 7, a, 1.0, name == "pmb_periodic", "lj");
  if (name == "pmb_volumes") {
    std::mt19937_64 vr(5);
    std::uniform_real_distribution<double> v(0.5, 1.5);
    for (auto& x : b.volume) x = v(vr) * a * a * a;
  }
  Options o;
  o.dt = 0.01;
  std::unique_ptr<Simulation> s;
  if (decoded) {
    cg::pd::sort_morton(b);
    Bonds bo = b.has_bonds() ? bonds_from_body(b) : build_bonds(b, delta);
    bo.decode_lengths();
    auto m = model(name, b);
    s = std::make_unique<Simulation>(std::move(b), std::move(m), o, std::move(bo));
  } else {
    s = simulate(b, model(name, b), o);
  }
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.01 * a, 0.01 * a);
  for (std::size_t i = 0; i < s->size(); ++i)
    for (int c = 0; c < 3; ++c) s->x()[3 * i + c] = s->body().x[3 * i + c] + u(rng);
  for (int c = 0; c < 3; ++c) s->x()[c] = s->x()[3 + c] + 0.05 * a;  // nodes 0 and 1 in contact
  Result r;
  s->compute_forces_only();
  r.force = s->force_density();
  r.energy = s->thermo().potential;
  r.stress = s->thermo().stress;
  s->setup();
  s->step();
  r.broken = s->bonds().broken_flags();
  if (name == "pmb_periodic") {
    EXPECT_FALSE(s->bonds().image.empty()) << "the image-shifted rows were not used";
  }
  return r;
}

}  // namespace

// Forces and energies within 1e-12 of the generic ones (the vector code sums in another order:
// round-off only), the same bonds broken after a step (the stretches differ by round-off, far
// less than their distance from the threshold). Runs every set the CPU has.
TEST(pdKernels, EveryInstructionSetMatchesGeneric) {
  const auto isas = kernel_isas();
  std::printf("instruction sets: %zu (best %s)\n", isas.size(), isas.back().c_str());
  for (const std::string name : {"pmb", "pmb_periodic", "pmb_volumes", "lps", "table", "pmb_bond", "linear_tensor"}) {
    const Result ref = evaluate(name, "generic");
    double fmax = 0;
    for (double f : ref.force) fmax = std::max(fmax, std::abs(f));
    ASSERT_GT(fmax, 0.0) << name;
    std::size_t nb = 0;
    for (auto x : ref.broken) nb += x;
    EXPECT_GT(nb, 0u) << name << ": no bond broke (the check would be empty)";
    for (const auto& isa : isas) {
      if (isa == "generic") continue;
      const Result r = evaluate(name, isa);
      double err = 0;
      for (std::size_t k = 0; k < r.force.size(); ++k) err = std::max(err, std::abs(r.force[k] - ref.force[k]));
      EXPECT_LT(err, 1e-12 * fmax) << name << " " << isa;
      EXPECT_NEAR(r.energy, ref.energy, 1e-12 * std::abs(ref.energy)) << name << " " << isa;
      double smax = 0;
      for (double x : ref.stress) smax = std::max(smax, std::abs(x));
      for (std::size_t c = 0; c < 6; ++c)
        EXPECT_NEAR(r.stress[c], ref.stress[c], 1e-12 * smax) << name << " " << isa << " stress component " << c;
      EXPECT_EQ(r.broken, ref.broken) << name << " " << isa;
    }
  }
  use_kernel_isa(isas.back());
}

// The lattice blocks' bonds are coded (at most 16 distinct lengths: 1 byte per bond), and the
// rows that read the codes (the AVX-512 PMB rows) give bitwise the forces, energy, stress and
// broken bonds they give from the same lengths stored as r0 (the codes' lengths are the exact
// doubles, their partial-volume factors the same vector operations).
TEST(pdKernels, CodedLengthsGiveTheBitsOfStoredLengths) {
  for (const std::string name : {"pmb", "pmb_periodic", "pmb_volumes"}) {
    Body b = block(9, 8, 7, a, 1.0, name == "pmb_periodic", "lj");
    const Bonds bo = build_bonds(b, delta);
    ASSERT_TRUE(bo.coded()) << name;
    EXPECT_EQ(bo.r0.size(), 0u);
    EXPECT_EQ(bo.lengths.size(), 8u) << name << ": sqrt(n), n = 1 .. 9 but 7";
    for (const auto& isa : kernel_isas()) {
      const Result coded = evaluate(name, isa), plain = evaluate(name, isa, true);
      EXPECT_EQ(coded.force, plain.force) << name << " " << isa;
      EXPECT_EQ(coded.energy, plain.energy) << name << " " << isa;
      EXPECT_EQ(coded.stress, plain.stress) << name << " " << isa;
      EXPECT_EQ(coded.broken, plain.broken) << name << " " << isa;
    }
  }
  use_kernel_isa(kernel_isas().back());
}
