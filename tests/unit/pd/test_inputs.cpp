// Inputs and loads: body.h5 (CSR bonds, per-bond micromodulus, force tables), boundary
// conditions, walls, pre-cracks, the stable-step warning.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/io/hdf5.hpp"
#include "pd_util.hpp"
#include "support/testing.hpp"

using namespace cg::pd;
using cg::pd::test::block;
using cg::pd::test::simulate;

namespace {
constexpr double a = 1.0, delta = 2.0001;

Options opts() {
  Options o;
  o.dt = 0.01;
  return o;
}

void displace(Simulation& s, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int d = 0; d < 3; ++d) s.x()[3 * i + d] = s.body().x[3 * i + d] + u(rng);
}

double max_diff(const std::vector<double>& p, const std::vector<double>& q, double* scale) {
  double m = 0;
  *scale = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    m = std::max(m, std::abs(p[k] - q[k]));
    *scale = std::max(*scale, std::abs(q[k]));
  }
  return m;
}
}  // namespace

// A hand-made body.h5 (the minimal subset of docs/schemas/body.md: nodes, CSR bonds, a scalar
// micromodulus) holding PMB's bonds with LAMMPS' partial volumes folded into c (c beta(|xi|), as a
// body carries its volumes): pmb_bond (no partial volumes of its own) gives PMB's forces, and
// linear_tensor (C = c beta/|xi| e e^T read from the scalar) the linearized PMB's. Tolerance 1e-12
// of the largest force (same arithmetic up to the order of a few products).
TEST(pdInputs, HandMadeBodyH5ReproducesPmbAndLinearPmb) {
  cg::testing::TempDir dir;
  Body b = block(6, 6, 6, a, 1.0, false, "lj");
  Options o = opts();
  o.contact = false;
  auto ref = simulate(b, make_pmb(1.0, delta, Failure{}), o);
  auto lin = simulate(b, make_linear_pmb(1.0, delta), o);
  {
    const auto f = cg::h5::File::create(dir / "body.h5");
    f.root().set_attr("units", std::string("lj"));
    f.root().set_attr("format", std::string("cg-body"));
    f.root().set_attr("schema_version", std::int64_t{1});
    const auto g = f.root().create("nodes");
    const auto n = static_cast<hsize_t>(b.nodes());
    g.write("x", b.x, {n, 3});
    g.write("volume", b.volume);
    g.write("mass", b.volume);  // rho = 1
    g.write("id", b.id);
    g.set_attr("lattice_spacing", a);
    const DirectedRows bo = directed_rows(build_bonds(b, delta));  // body.h5 lists each bond from both ends
    std::vector<double> c;
    for (std::size_t i = 0; i < b.nodes(); ++i)
      for (auto k = bo.offsets[i]; k < bo.offsets[i + 1]; ++k) {
        const auto j = static_cast<std::size_t>(bo.partner[static_cast<std::size_t>(k)]);
        const double r =
            std::hypot(b.x[3 * j] - b.x[3 * i], b.x[3 * j + 1] - b.x[3 * i + 1], b.x[3 * j + 2] - b.x[3 * i + 2]);
        c.push_back(partial_volume_scale(r, delta, 0.5 * a));
      }
    const auto bg = f.root().create("bonds");
    bg.write("offsets", bo.offsets);
    bg.write("partners", bo.partner);
    bg.write("micromodulus", c);
  }
  const Body rb = cg::body::read_body(dir / "body.h5");
  ASSERT_TRUE(rb.has_bonds());
  auto perbond = simulate(rb, make_pmb_per_bond(delta, Failure{}, rb), o);
  auto tensor = simulate(rb, make_linear_tensor(Failure{}, rb), o);
  for (auto* s : {ref.get(), perbond.get(), lin.get(), tensor.get()}) {
    displace(*s, 9);  // same ids -> same Morton order -> same displacements
    s->compute_forces_only();
  }
  double scale = 0;
  const double d1 = max_diff(perbond->force_density(), ref->force_density(), &scale);
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(d1, 1e-12 * scale);
  const double d2 = max_diff(tensor->force_density(), lin->force_density(), &scale);
  EXPECT_GT(scale, 0.0);
  EXPECT_LT(d2, 1e-12 * scale);
}

// Fixed nodes stay put, prescribed-velocity nodes move at that velocity (exactly), a wall keeps
// nodes on its side (penetration bounded by k d^2 balancing the inertia), a body force
// accelerates a free body at b/rho (momentum grows as b V t to round-off).
TEST(pdInputs, BoundaryConditionsAndWalls) {
  Options o = opts();
  BoundaryCondition fix;
  fix.kind = BoundaryCondition::Kind::fixed;
  fix.lo = {-1, -1, -1};
  fix.hi = {10, 10, 0.6};  // bottom layer
  BoundaryCondition pull;
  pull.kind = BoundaryCondition::Kind::velocity;
  pull.lo = {-1, -1, 5.4};
  pull.hi = {10, 10, 10};  // top layer
  pull.value = {0, 0, 0.01};
  o.boundaries = {fix, pull};
  auto s = simulate(block(6, 6, 6, a, 1.0, false, "lj"), make_pmb(1.0, delta, Failure{}), o);
  s->setup();
  s->run(100);
  for (std::size_t i = 0; i < s->size(); ++i) {
    const double z0 = s->body().x[3 * i + 2];
    if (z0 < 0.6) {
      EXPECT_EQ(s->x()[3 * i + 2], z0);
    }
    if (z0 > 5.4) {
      EXPECT_NEAR(s->x()[3 * i + 2], z0 + 100 * 0.01 * 0.01, 1e-12);
    }
  }
  // Wall: a body moving down onto a wall at z = 0.
  Options w = opts();
  Wall wall;
  wall.axis = 2;
  wall.position = 0.0;
  wall.side = 1;
  wall.k = 1e3;
  w.walls = {wall};
  Body b = block(4, 4, 4, a, 1.0, false, "lj");
  for (std::size_t i = 0; i < b.nodes(); ++i) b.velocity[3 * i + 2] = -0.2;
  auto ws = simulate(b, make_pmb(1.0, delta, Failure{}), w);
  ws->setup();
  double zmin = 1e9;
  for (int k = 0; k < 1000; ++k) {
    ws->step();
    for (std::size_t i = 0; i < ws->size(); ++i) zmin = std::min(zmin, ws->x()[3 * i + 2]);
  }
  EXPECT_LT(zmin, 0.0);   // it touched the wall
  EXPECT_GT(zmin, -0.1);  // but did not pass through
  double vz = 0;
  for (std::size_t i = 0; i < ws->size(); ++i) vz += ws->v()[3 * i + 2];
  EXPECT_GT(vz, 0.0);  // bounced
  // Body force on a free body.
  Options bf = opts();
  BoundaryCondition g;
  g.kind = BoundaryCondition::Kind::body_force;
  g.lo = {-1, -1, -1};
  g.hi = {10, 10, 10};
  g.value = {0, 0, -0.5};
  bf.boundaries = {g};
  auto gs = simulate(block(4, 4, 4, a, 2.0, false, "lj"), make_pmb(1.0, delta, Failure{}), bf);
  gs->setup();
  gs->run(50);
  double pz = 0;
  for (std::size_t i = 0; i < gs->size(); ++i) pz += gs->body().mass[i] * gs->v()[3 * i + 2];
  EXPECT_NEAR(pz, -0.5 * 64 * 50 * 0.01, 1e-10);
}

// Prescribed displacement: the gripped nodes follow x0 + d min(t/ramp, 1) exactly at every step.
// After the bar (linear PMB: exactly quadratic energy) is relaxed by a T = 0 Langevin friction,
// it is in static equilibrium, so (Clapeyron) its elastic energy equals minus half the work of
// the grip reactions, U = -(1/2) d . F_grip, and the two grips' reactions balance. Tolerance
// 1e-6 relative: the residual of the damped relaxation after 60 decay times is far below it.
TEST(pdInputs, PrescribedDisplacementClapeyron) {
  Options o;
  o.dt = 0.1;
  o.ensemble = "langevin";
  o.temperature = 0.0;
  o.tau = 4.0;
  o.contact = false;
  BoundaryCondition fix;
  fix.name = "left";
  fix.kind = BoundaryCondition::Kind::fixed;
  fix.lo = {-1, -1, -1};
  fix.hi = {2.0, 10, 10};  // x0 = 0.5, 1.5
  BoundaryCondition grip;
  grip.name = "right";
  grip.kind = BoundaryCondition::Kind::displacement;
  grip.lo = {28.0, -1, -1};
  grip.hi = {40, 10, 10};  // x0 = 28.5, 29.5
  grip.value = {0.03, 0.0, 0.0};
  grip.ramp = 20.0;
  o.boundaries = {fix, grip};
  auto s = simulate(block(30, 3, 3, 1.0, 1.0, false, "lj"), make_linear_pmb(1.0, 2.0001), o);
  s->setup();
  const auto& x0 = s->body().x;
  for (int k = 1; k <= 6000; ++k) {
    s->step();
    const double r = std::min(s->time() / grip.ramp, 1.0);
    if (k % 97 != 0 && k != 200) continue;
    for (std::size_t i = 0; i < s->size(); ++i) {
      if (x0[3 * i] > 28.0) {
        ASSERT_EQ(s->x()[3 * i], x0[3 * i] + 0.03 * r) << "step " << k;
        ASSERT_EQ(s->x()[3 * i + 1], x0[3 * i + 1]);
      } else if (x0[3 * i] < 2.0) {
        ASSERT_EQ(s->x()[3 * i], x0[3 * i]);
      }
    }
  }
  const ThermoRow t = s->thermo();
  ASSERT_EQ(t.group_force.size(), 2u);
  const double Fr = t.group_force[1][0], Fl = t.group_force[0][0];
  EXPECT_LT(Fr, 0.0);  // the bar pulls the grip back
  EXPECT_NEAR(t.potential, -0.5 * 0.03 * Fr, 1e-6 * t.potential);
  EXPECT_NEAR(Fl, -Fr, 1e-6 * std::abs(Fr));
  EXPECT_LT(t.kinetic, 1e-10 * t.potential);
  // Interior displacement increases monotonically along the bar (no oscillation left).
  double umax_left = 0;
  for (std::size_t i = 0; i < s->size(); ++i)
    if (x0[3 * i] > 14 && x0[3 * i] < 15) umax_left = std::max(umax_left, s->x()[3 * i] - x0[3 * i]);
  EXPECT_GT(umax_left, 0.3 * 0.03);
  EXPECT_LT(umax_left, 0.7 * 0.03);
}

// A pre-crack cuts exactly the bonds crossing the plane z = 2.5 inside the rectangle; damage
// is nonzero only on nodes within a horizon of it.
TEST(pdInputs, PrecrackAndDamage) {
  auto s = simulate(block(6, 6, 6, a, 1.0, false, "lj"), make_pmb(1.0, delta, Failure{}), opts());
  const double p0[3] = {-1, -1, 3.0}, u[3] = {10, 0, 0}, w[3] = {0, 10, 0};
  const std::size_t cut = precrack(s->bonds(), s->body(), p0, u, w);
  std::size_t expect = 0;
  const auto& b = s->bonds();
  const auto& x0 = s->body().x;
  for (std::size_t i = 0; i < s->size(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const double zi = x0[3 * i + 2], zj = x0[3 * static_cast<std::size_t>(b.partner[k]) + 2];
      expect += (zi - 3.0) * (zj - 3.0) < 0;
    }
  EXPECT_EQ(cut, expect);
  EXPECT_GT(cut, 0u);
  const auto d = s->damage();
  for (std::size_t i = 0; i < s->size(); ++i) {
    if (std::abs(x0[3 * i + 2] - 3.0) > delta) {
      EXPECT_EQ(d[i], 0.0);
    } else {
      EXPECT_GT(d[i], 0.0);
    }
  }
}

// The stable-step estimate is a real bound: velocity Verlet blows up for a step a few times
// above it, not at 0.5 of it; and cg-pd warns when run.dt exceeds it.
TEST(pdInputs, StableStep) {
  auto probe = simulate(block(6, 6, 6, a, 1.0, true, "lj"), make_linear_pmb(1.0, delta), opts());
  const double dtc = probe->stable_dt();
  auto energy_after = [&](double f) {
    Options o;
    o.dt = f * dtc;
    o.contact = false;
    auto s = simulate(block(6, 6, 6, a, 1.0, true, "lj"), make_linear_pmb(1.0, delta), o);
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g(0, 1e-3);
    for (auto& v : s->v()) v = g(rng);
    s->setup();
    const double e0 = s->thermo().total;
    s->run(400);
    return s->thermo().total / e0;
  };
  EXPECT_NEAR(energy_after(0.5), 1.0, 0.05);
  const double big = energy_after(2.5);
  EXPECT_TRUE(!std::isfinite(big) || big > 1e3) << big;
  cg::testing::TempDir dir;
  dir.write(
      "run.toml",
      "units = \"lj\"\n[body]\nsource = \"lattice\"\nspacing = 1.0\nregion = \"block\"\nlo = [0,0,0]\n"
      "hi = [5,5,5]\ndensity = 1.0\n[model]\nname = \"pmb\"\nc = 1.0\nhorizon = 2.0001\n[run]\ndt = 5.0\nsteps = 0\n");
  const auto r = cg::testing::run("cd '" + dir.path().string() + "' && " + cg::testing::tool("cg-pd").string() +
                                  " -q -c run.toml -o pd.h5");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("exceeds the stable step"), std::string::npos) << r.err;
}

// LAMMPS data file (atom_style peri) parsing: numbers in any C format (signs, exponents), extra
// columns (image flags) ignored, Velocities matched by id; a malformed number is one error naming
// the file and line.
TEST(pdInputs, LammpsPeriDataParsing) {
  cg::testing::TempDir dir;
  const std::string head =
      "title\n\n2 atoms\n1 atom types\n-1 1 xlo xhi\n-1 1 ylo yhi\n-1 1 zlo zhi\n\nAtoms # peri\n\n";
  dir.write("ok.data", head +
                           "1 1 1.25e-10 2200 +0.5e-3 -0.0 0 0 0 0\n2 1 1.25E-10 2.2e3 0.0005 0.0005 0 1 0 0\n\n"
                           "Velocities\n\n2 1.5 -2 0\n1 0 0 +3\n");
  const Body b = read_lammps_peri_data(dir / "ok.data", "si");
  ASSERT_EQ(b.nodes(), 2u);
  EXPECT_EQ(b.id[1], 2);
  EXPECT_DOUBLE_EQ(b.volume[1], 1.25e-10);
  EXPECT_DOUBLE_EQ(b.density(1), 2200.0);
  EXPECT_DOUBLE_EQ(b.x[0], 0.5e-3);
  EXPECT_DOUBLE_EQ(b.x[4], 0.0005);
  EXPECT_DOUBLE_EQ(b.velocity[3], 1.5);
  EXPECT_DOUBLE_EQ(b.velocity[2], 3.0);
  // Velocities in the atoms' order (as LAMMPS' write_data lists them: read without matching ids).
  dir.write("ordered.data", head +
                                "1 1 1.25e-10 2200 0 0 0\n2 1 1.25e-10 2200 0.0005 0.0005 0\n\n"
                                "Velocities\n\n1 0 0 +3\n2 1.5 -2 0\n");
  const Body o = read_lammps_peri_data(dir / "ordered.data", "si");
  EXPECT_EQ(o.velocity, (std::vector<double>{0, 0, 3, 1.5, -2, 0}));
  dir.write("bad.data", head + "1 1 1.25e-10 2200 0 0 0\n2 1 1.25e-10 2200 0.0005 0.0x05 0\n");
  try {
    (void)read_lammps_peri_data(dir / "bad.data", "si");
    FAIL() << "no error for a malformed number";
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.data:12: expected 'id type volume density x y z'"), std::string::npos)
        << e.what();
  }
}

// A data file of 40,000 atoms and their velocities, large enough that its lines are parsed in
// parallel blocks: read whole it gives every atom its own line's values; with errors, the one
// reported is that of the first bad line in the file, as a line-by-line reading reports it,
// whichever block it is in: a bad atom line before a bad velocity line and the reverse, two bad
// atom lines far apart, and atoms past the header's count (an error at the first of them, after
// an earlier line's own error).
TEST(pdInputs, LargeLammpsDataReportsTheFirstBadLine) {
  constexpr int n = 40000;
  const int first_atom_line = 11;  // the title is line 1, the header and "Atoms # peri" lines 2-10
  auto file = [&](int natoms_header, int atoms, const std::map<int, std::string>& bad) {
    std::ostringstream s;
    s << "title\n\n"
      << natoms_header << " atoms\n1 atom types\n0 100 xlo xhi\n0 100 ylo yhi\n0 100 zlo zhi\n\n"
      << "Atoms # peri\n\n";
    int line = first_atom_line - 1;
    auto put = [&](const std::string& text) {
      ++line;
      const auto it = bad.find(line);
      s << (it != bad.end() ? it->second : text) << '\n';
    };
    for (int k = 1; k <= atoms; ++k)
      put(std::to_string(k) + " 1 1e-3 2 " + std::to_string(k % 97) + " " + std::to_string(k % 89) + " 0.5");
    s << "\nVelocities\n\n";
    line += 3;
    for (int k = 1; k <= atoms; ++k) put(std::to_string(k) + " 0.25 -1 " + std::to_string(k));
    return s.str();
  };
  cg::testing::TempDir dir;
  dir.write("ok.data", file(n, n, {}));
  const Body b = read_lammps_peri_data(dir / "ok.data", "si");
  ASSERT_EQ(b.nodes(), static_cast<std::size_t>(n));
  for (std::size_t k = 0; k < b.nodes(); ++k) {
    const auto id = static_cast<int>(b.id[k]);
    ASSERT_EQ(id, static_cast<int>(k) + 1);
    ASSERT_EQ(b.x[3 * k], id % 97);
    ASSERT_EQ(b.x[3 * k + 1], id % 89);
    ASSERT_EQ(b.velocity[3 * k + 2], id);
  }
  const int vel0 = first_atom_line + n + 3;  // the first Velocities line
  auto error_of = [&](int natoms_header, int atoms, const std::map<int, std::string>& bad) {
    dir.write("bad.data", file(natoms_header, atoms, bad));
    try {
      (void)read_lammps_peri_data(dir / "bad.data", "si");
    } catch (const cg::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string atom_err = ": expected 'id type volume density x y z'", vel_err = ": expected 'id vx vy vz'";
  const std::string x = "7 1 1e-3 2 0.5 0.5 0.x5", v = "7 0.25 -1 0.x5";  // a malformed number each
  std::string e = error_of(n, n, {{30000, x}, {vel0 + 5, v}});
  EXPECT_NE(e.find("bad.data:30000" + atom_err), std::string::npos) << e;
  e = error_of(n, n, {{vel0 + 5, v}, {vel0 + 39000, v}});
  EXPECT_NE(e.find("bad.data:" + std::to_string(vel0 + 5) + vel_err), std::string::npos) << e;
  e = error_of(n, n, {{39000, x}, {20, x}});
  EXPECT_NE(e.find("bad.data:20" + atom_err), std::string::npos) << e;
  const std::string past = error_of(n - 2, n, {});
  EXPECT_NE(past.find("bad.data:" + std::to_string(first_atom_line + n - 2) + ": more atoms than the header's " +
                      std::to_string(n - 2)),
            std::string::npos)
      << past;
  e = error_of(n - 2, n, {{first_atom_line + n - 2, x}});
  EXPECT_NE(e.find("bad.data:" + std::to_string(first_atom_line + n - 2) + atom_err), std::string::npos) << e;
  e = error_of(n - 2, n, {{100, x}});
  EXPECT_NE(e.find("bad.data:100" + atom_err), std::string::npos) << e;
}

// The Atoms section's style comment (write_data writes "Atoms # peri"): another style is one
// error naming the file, the line and the style, not 7 columns of another layout read as peri's.
TEST(pdInputs, LammpsDataOfAnotherAtomStyleIsRejected) {
  cg::testing::TempDir dir;
  const std::string head = "title\n\n1 atoms\n1 atom types\n-1 1 xlo xhi\n-1 1 ylo yhi\n-1 1 zlo zhi\n\n";
  const std::string atom = "\n\n1 1 1.25e-10 2200 0 0 0\n";
  dir.write("atomic.data", head + "Atoms # atomic" + atom);
  try {
    (void)read_lammps_peri_data(dir / "atomic.data", "si");
    FAIL() << "no error for an atom_style atomic data file";
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("atomic.data:9: Atoms section is atom_style 'atomic', expected 'peri'"),
              std::string::npos)
        << e.what();
  }
  for (const char* ok : {"Atoms # peri", "Atoms", "Atoms #peri", "Atoms  # peri  "}) {
    dir.write("ok.data", head + ok + atom);
    EXPECT_EQ(read_lammps_peri_data(dir / "ok.data", "si").nodes(), 1u) << ok;
  }
}

// Found by fuzz_data: a node 1e94 cells from the others made sort_morton convert an
// out-of-range double to an integer (undefined behaviour; on x86-64 the far node got the
// origin's code and sorted first). The cell index saturates at the code's 21 bits per axis: the
// far node sorts after the others, which keep their order along x.
TEST(pdInputs, MortonOrderSaturatesForAFarNode) {
  Body b = block(3, 1, 1, 1.0, 1.0, false);
  b.x[0] = 1e94;  // node id 1
  const auto perm = sort_morton(b);
  ASSERT_EQ(perm.size(), 3u);
  EXPECT_EQ(perm, (std::vector<std::size_t>{1, 2, 0}));
  EXPECT_EQ(b.id[2], 1);
  EXPECT_EQ(b.x[0], 1.5);
}
