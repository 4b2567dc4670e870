// The spherical indenter (cg/pd/simulation.hpp) against LAMMPS' fix indent sphere itself: the same
// points (cg-pd's nodes, displaced at random so that many sit inside the sphere at scattered
// distances) as LAMMPS atoms with no pair forces (pair_style zero) under fix indent K V sphere, R:
// per node the force V f_indent (cg-pd: the change of the force density when the indenter is
// switched on) equals the atom's force, the thermo's indenter energy equals fix indent's scalar
// (K/3 sum (R - r)^3) and its indenter force the fix's vector (the force on the indenter).
// Tolerance 1e-12 relative: the same double-precision expressions summed in different orders.
#include <gtest/gtest.h>
#include <lammps/library.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cg/pd/model.hpp"
#include "pd_util.hpp"

using namespace cg::pd;

namespace {

struct LammpsIndent {
  std::vector<double> f;  // 3 per atom, in creation order
  double energy = 0;
  double force[3] = {0, 0, 0};
};

LammpsIndent lammps_indent(const std::vector<double>& x, double k, const Indenter& id) {
  const char* args[] = {"liblammps", "-screen", "none", "-log", "none", "-nocite"};
  void* lmp = lammps_open_no_mpi(6, const_cast<char**>(args), nullptr);
  auto cmd = [&](const std::string& c) { lammps_command(lmp, c.c_str()); };
  cmd("units lj");
  cmd("boundary f f f");
  cmd("atom_style atomic");
  cmd("atom_modify map array");
  cmd("region box block -10 20 -10 20 -10 20 units box");
  cmd("create_box 1 box");
  cmd("mass 1 1.0");
  char b[256];
  const std::size_t n = x.size() / 3;
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "create_atoms 1 single %.17g %.17g %.17g units box", x[3 * i], x[3 * i + 1],
                  x[3 * i + 2]);
    cmd(b);
  }
  cmd("pair_style zero 1.0");
  cmd("pair_coeff * *");
  std::snprintf(b, sizeof b, "fix ind all indent %.17g sphere %.17g %.17g %.17g %.17g units box", k, id.center[0],
                id.center[1], id.center[2], id.radius);
  cmd(b);
  cmd("run 0");
  LammpsIndent r{std::vector<double>(x.size(), 0.0)};
  lammps_gather_atoms(lmp, const_cast<char*>("f"), 1, 3, r.f.data());
  auto* e = static_cast<double*>(lammps_extract_fix(lmp, "ind", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR, 0, 0));
  r.energy = *e;
  lammps_free(e);
  for (int c = 0; c < 3; ++c) {
    auto* v = static_cast<double*>(lammps_extract_fix(lmp, "ind", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, c, 0));
    r.force[c] = *v;
    lammps_free(v);
  }
  lammps_close(lmp);
  return r;
}

}  // namespace

TEST(PdIndenter, ForceEnergyAndReactionEqualLammpsFixIndentSphere) {
  constexpr double a = 0.8;  // node volume a^3 != 1: the force density is scaled by V
  Options o;
  o.dt = 1e-3;
  o.contact = false;
  Options on = o;
  on.indenter.enabled = true;
  on.indenter.center = {2.9, 3.1, 5.2};
  on.indenter.radius = 2.5;
  on.indenter.k = 3.7;  // force density / length^2
  auto with = test::simulate(test::block(8, 8, 5, a, 1.0, false, "lj"), make_pmb(1.0, 1.7 * a, Failure{}), on);
  auto without = test::simulate(test::block(8, 8, 5, a, 1.0, false, "lj"), make_pmb(1.0, 1.7 * a, Failure{}), o);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.3 * a, 0.3 * a);
  for (std::size_t q = 0; q < with->x().size(); ++q) with->x()[q] += u(rng);
  without->x() = with->x();
  with->compute_forces_only();
  without->compute_forces_only();
  const double V = a * a * a;
  const LammpsIndent ref = lammps_indent(with->x(), on.indenter.k * V, on.indenter);
  double fmax = 0, err = 0;
  std::size_t inside = 0;
  for (std::size_t q = 0; q < ref.f.size(); ++q) fmax = std::max(fmax, std::abs(ref.f[q]));
  for (std::size_t i = 0; i < with->size(); ++i) {
    inside += ref.f[3 * i] != 0 || ref.f[3 * i + 1] != 0 || ref.f[3 * i + 2] != 0 ? 1 : 0;
    for (std::size_t c = 0; c < 3; ++c) {
      const double f = V * (with->force_density()[3 * i + c] - without->force_density()[3 * i + c]);
      err = std::max(err, std::abs(f - ref.f[3 * i + c]));
    }
  }
  ASSERT_GT(inside, 20u);  // the indenter acts on many nodes
  EXPECT_LT(err, 1e-12 * fmax) << "largest force " << fmax;
  const ThermoRow t = with->thermo();
  EXPECT_NEAR(t.indenter_energy, ref.energy, 1e-12 * ref.energy);
  const double fn = std::hypot(ref.force[0], ref.force[1], ref.force[2]);
  for (std::size_t c = 0; c < 3; ++c) EXPECT_NEAR(t.indenter_force[c], ref.force[c], 1e-12 * fn) << "component " << c;
  EXPECT_GT(ref.force[2], 0.1 * fn);  // the sphere sits above most of the nodes it touches
  const ThermoRow t0 = without->thermo();
  for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(t0.indenter_force[c], 0.0);
}
