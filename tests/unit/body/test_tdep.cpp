// The tdep body (cg/body/tdep.hpp): effective force constants fitted to forces, checked against
// embedded LAMMPS: exact recovery of harmonic springs, the T -> 0 limit equal to cg-body's T = 0
// body, and at T* = 0.1 the elastic constants and the dispersion of the MD crystal itself.
#include <gtest/gtest.h>
#include <lammps/library.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <random>

#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/body/tdep.hpp"
#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/dispersion/lattice_dynamics.hpp"
#include "cg/dispersion/path.hpp"
#include "cg/dispersion/trajectory_modes.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::body;

namespace {
const double kA = 1.5874010519681994;  // fcc LJ at reduced density 1.0

// An open LAMMPS instance (no MPI, no output) for the tests' own runs.
struct Lmp {
  void* h;
  Lmp() {
    const char* args[] = {"liblammps", "-screen", "none", "-log", "none", "-nocite"};
    h = lammps_open_no_mpi(6, const_cast<char**>(args), nullptr);
  }
  ~Lmp() { lammps_close(h); }
  void cmd(const std::string& c) { lammps_command(h, c.c_str()); }
  std::vector<double> gather(const char* name) {
    std::vector<double> v(3 * static_cast<std::size_t>(lammps_get_natoms(h)));
    lammps_gather_atoms(h, const_cast<char*>(name), 1, 3, v.data());
    return v;
  }
};

std::vector<std::string> fcc(int n, const std::string& style) {
  const std::string m = std::to_string(n);
  return {"units lj",
          "atom_style " + style,
          "atom_modify map array",
          "boundary p p p",
          "lattice fcc 1.0",
          "region box prism 0 " + m + " 0 " + m + " 0 " + m + " 0 0 0",
          style == "bond" ? "create_box 1 box bond/types 2 extra/bond/per/atom 20" : "create_box 1 box",
          "create_atoms 1 box",
          "mass 1 1.0"};
}

// Samples of forces at displacements from the lattice, computed by LAMMPS: frames of random
// displacements (uniform in [-h, h] per component); with `pairs` each frame is followed by its
// negative (the quadratic part of the forces cancels in the fit).
ForceSamples lammps_samples(Lmp& l, int frames, double h, bool pairs, unsigned seed) {
  ForceSamples s;
  const std::vector<double> x0 = l.gather("x");
  const std::size_t n3 = x0.size();
  double lo[3], hi[3], xy, yz, xz;
  int pf[3], bf;
  lammps_extract_box(l.h, lo, hi, &xy, &yz, &xz, pf, &bf);
  AtomSet& a = s.atoms;
  a.box.lo = {lo[0], lo[1], lo[2]};
  a.box.len = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  a.mean = x0;
  a.covariance.assign(3 * n3, 0.0);
  a.mass.assign(n3 / 3, 1.0);
  a.species.assign(n3 / 3, 1);
  a.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-h, h);
  std::vector<double> u(n3), x(n3);
  for (int t = 0; t < frames; ++t) {
    for (auto& v : u) v = U(rng);
    for (int sign : {1, -1}) {
      if (sign < 0 && !pairs) break;
      for (std::size_t k = 0; k < n3; ++k) x[k] = x0[k] + sign * u[k];
      lammps_scatter_atoms(l.h, const_cast<char*>("x"), 1, 3, x.data());
      l.cmd("run 0");
      const std::vector<double> f = l.gather("f");
      for (std::size_t k = 0; k < n3; ++k) s.u.push_back(sign * u[k]);
      s.f.insert(s.f.end(), f.begin(), f.end());
      ++s.frames;
    }
  }
  return s;
}

struct Elastic {
  double C11, C12, C44;
};
// The body's constants as tests/unit/homogenize/test_elastic.cpp defines them: second
// derivatives of the (linearized) energy per volume, C44 for the symmetric shear.
Elastic body_constants(const Body& b) {
  const auto c = elastic_tensor(b);
  return {c(0, 0), c(0, 4), 0.25 * (c(1, 1) + c(1, 3) + c(3, 1) + c(3, 3))};
}
}  // namespace

// Zero-rest-length springs (LAMMPS bond_style harmonic, r0 = 0: E = K r^2, forces exactly linear
// in the displacements) between nearest (K = 3) and second (K = 1.25) neighbours of a 108-atom
// fcc crystal, forces from LAMMPS at random displacements of 0.1 (not small): the fit returns
// Phi = -2K I for the two shells and 0 for the third and fourth, to round-off (1e-10 of 2K;
// the data are exactly of the model's form), with a residual at round-off.
TEST(body_Tdep, FitRecoversLammpsHarmonicSpringsExactly) {
  Lmp l;
  for (const auto& c : fcc(3, "bond")) l.cmd(c);
  for (const auto& c :
       {"pair_style zero 1.7", "pair_coeff * *", "bond_style harmonic", "bond_coeff 1 3.0 0.0", "bond_coeff 2 1.25 0.0",
        "special_bonds lj/coul 0 1 1", "create_bonds many all all 1 1.0 1.2", "create_bonds many all all 2 1.5 1.65"})
    l.cmd(c);
  ForceSamples s = lammps_samples(l, 6, 0.1, false, 7);
  TdepOptions o;
  o.cutoff = 2.3;  // shells at 1.12, 1.59, 1.94, 2.24 (half box width 2.38)
  const TdepFit fit = fit_force_constants(s, o);
  ASSERT_EQ(fit.orbits.size(), 4u);
  EXPECT_EQ(fit.symmetry_operations, 48);
  EXPECT_EQ(fit.orbits[0].size, 12);
  EXPECT_EQ(fit.orbits[0].parameters, 3);  // fcc nearest neighbour: xx, zz, xy
  const double K[4] = {3.0, 1.25, 0, 0};
  for (std::size_t r = 0; r < fit.R.size(); ++r) {
    const double len = fit.R[r].norm();
    const int shell = len < 1.3 ? 0 : len < 1.7 ? 1 : len < 2.1 ? 2 : 3;
    const Eigen::Matrix3d want = -2 * K[shell] * Eigen::Matrix3d::Identity();
    EXPECT_LT((fit.Phi[r] - want).cwiseAbs().maxCoeff(), 1e-10 * 6) << "R = " << fit.R[r].transpose();
  }
  // The residual comes from the normal equations (sum f^2 - 2 theta.h + theta.G theta), whose
  // cancellation leaves ~sqrt(machine epsilon): measured 3.7e-8.
  EXPECT_LT(fit.relative_residual, 1e-6);
}

// T -> 0: forces of embedded LAMMPS (lj/cut 2.2 at density 1.0; no shell within 0.04 of the
// cutoff) at random displacements of 3e-5 and their negatives: the fit's blocks equal cg-body's
// T = 0 force constants (analytic Hessians of the pair potential, -V_I V_J C) and the tdep body's
// C11, C12, C44 equal the T = 0 body's, to 1e-6 relative (the quartic terms of the forces leave
// O(h^2) ~ 1e-8; LAMMPS' force round-off ~1e-15 / 1e-4 displacement ~ 1e-11).
TEST(body_Tdep, SmallDisplacementLimitIsTheZeroTemperatureBody) {
  Lmp l;
  for (const auto& c : fcc(4, "atomic")) l.cmd(c);
  l.cmd("pair_style lj/cut 2.2");
  l.cmd("pair_coeff * * 1.0 1.0");
  ForceSamples s = lammps_samples(l, 3, 3e-5, true, 11);
  s.atoms.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.2\n";
  TdepOptions o;
  o.cutoff = 2.3;
  const TdepFit fit = fit_force_constants(s, o);
  std::printf("fit: %zu vectors, %zu orbits, residual %.3e, |f| %.3e, Phi0 %.6f\n", fit.R.size(), fit.orbits.size(),
              fit.relative_residual, std::abs(s.f[0]), fit.Phi[0](0, 0));
  AtomSet exact = s.atoms;
  BodyOptions bo;
  bo.horizon = 2.3;
  const Body t0 = build_body(exact, bo);
  const Body td = build_tdep_body(s.atoms, fit, 0.0);
  // Every bond of the T = 0 body (node 0) against the fitted block of its lattice vector.
  const double V = t0.volume[0];
  double scale = 0, worst = 0;
  for (auto k = static_cast<std::size_t>(t0.offsets[0]); k < static_cast<std::size_t>(t0.offsets[1]); ++k) {
    const Eigen::Vector3d z(t0.zeta[3 * k], t0.zeta[3 * k + 1], t0.zeta[3 * k + 2]);
    const Eigen::Matrix3d Phi0 = -V * V * Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&t0.C[9 * k]);
    std::size_t r = 0;
    while (r < fit.R.size() && (fit.R[r] - z).norm() > 1e-6) ++r;
    ASSERT_LT(r, fit.R.size()) << z.transpose();
    scale = std::max(scale, Phi0.cwiseAbs().maxCoeff());
    worst = std::max(worst, (fit.Phi[r] - Phi0).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-6 * scale);
  const Elastic a = body_constants(t0), b = body_constants(td);
  std::printf("T=0 body C11 %.8f C12 %.8f C44 %.8f | tdep %.8f %.8f %.8f | block error %.2e\n", a.C11, a.C12, a.C44,
              b.C11, b.C12, b.C44, worst / scale);
  EXPECT_NEAR(b.C11, a.C11, 1e-6 * a.C11);
  EXPECT_NEAR(b.C12, a.C12, 1e-6 * a.C11);
  EXPECT_NEAR(b.C44, a.C44, 1e-6 * a.C11);
}

namespace {
// The crystal of an MD elastic-constant run: 4x4x4 fcc cells of conventional side a in a
// LAMMPS unit style, its pair commands and the Langevin run's timestep and damping.
struct MdSystem {
  std::string units = "lj";
  double a = kA;  // [L]
  std::vector<std::string> pair = {"pair_style lj/cut 2.5", "pair_coeff * * 1.0 1.0"};
  double mass = 1.0, timestep = 0.005, damping = 1.0;
  double nktv2p = 1.0;  // LAMMPS pressure = nktv2p x energy / volume
};

// Mean pressure tensor (pxx pyy pzz pxy, LAMMPS' sign: compression positive, in energy per
// volume) of the system after the box deformation x -> (1 + exx) x + gxy y, with its standard
// error from `blocks` block means. T = 0: one static evaluation (error 0); T > 0: Langevin NVT
// run, 2000 steps of equilibration, blocks of `steps` steps.
struct Stress {
  Eigen::Vector4d p = Eigen::Vector4d::Zero(), err = Eigen::Vector4d::Zero();
};
Stress md_stress(const MdSystem& sys, double exx, double gxy, double T, int blocks, int steps, int seed) {
  Lmp l;
  char buf[256];
  for (const std::string& c :
       {"units " + sys.units, std::string("atom_style atomic"), std::string("atom_modify map array"),
        std::string("boundary p p p"), "lattice fcc " + std::to_string(sys.units == "lj" ? 1.0 : sys.a),
        std::string("region box prism 0 4 0 4 0 4 0 0 0"), std::string("create_box 1 box"),
        std::string("create_atoms 1 box")})
    l.cmd(c);
  std::snprintf(buf, sizeof buf, "mass 1 %.17g", sys.mass);
  l.cmd(buf);
  for (const auto& c : sys.pair) l.cmd(c);
  std::snprintf(buf, sizeof buf, "change_box all x scale %.17g xy final %.17g remap units box", 1 + exx,
                gxy * 4 * sys.a);
  l.cmd(buf);
  Stress s;
  const char* keys[4] = {"pxx", "pyy", "pzz", "pxy"};
  if (T == 0) {
    l.cmd("thermo_style custom step pxx pyy pzz pxy");
    l.cmd("run 0");
    for (int k = 0; k < 4; ++k) s.p[k] = lammps_get_thermo(l.h, keys[k]) / sys.nktv2p;
    return s;
  }
  std::snprintf(buf, sizeof buf, "velocity all create %.17g %d dist gaussian mom yes rot no", T, seed);
  l.cmd(buf);
  l.cmd("fix 1 all nve");
  std::snprintf(buf, sizeof buf, "fix 2 all langevin %.17g %.17g %.17g %d zero yes", T, T, sys.damping, seed + 1);
  l.cmd(buf);
  std::snprintf(buf, sizeof buf, "timestep %.17g", sys.timestep);
  l.cmd(buf);
  l.cmd("run 2000");
  std::snprintf(buf, sizeof buf,
                "fix av all ave/time 10 %d %d c_thermo_press[1] c_thermo_press[2] c_thermo_press[3] c_thermo_press[4]",
                steps / 10, steps);
  l.cmd(buf);
  std::vector<Eigen::Vector4d> m;
  for (int b = 0; b < blocks; ++b) {
    l.cmd("run " + std::to_string(steps));
    Eigen::Vector4d v;
    for (int k = 0; k < 4; ++k) {
      auto* x = static_cast<double*>(lammps_extract_fix(l.h, "av", 0, 1, k, 0));
      v[k] = *x / sys.nktv2p;
      lammps_free(x);
    }
    m.push_back(v);
  }
  for (const auto& v : m) s.p += v / blocks;
  for (const auto& v : m) s.err += (v - s.p).cwiseAbs2() / (blocks - 1.0);
  s.err = (s.err / blocks).cwiseSqrt();
  return s;
}

// Isothermal C11, C12, C44 of the MD crystal in the body's convention (second derivatives of
// the free energy per reference volume at symmetric strains, what elastic_tensor gives), from
// the Cauchy stress sigma = -p of runs at exx = +-e and gxy = +-e about a state of mean stress
// S = -p0 (hydrostatic): C11 = d sigma_xx/d e_xx, C12 = d sigma_yy/d e_xx + S,
// C44 = d sigma_xy/d gamma - S/2 (sigma = J^-1 dW/dF F^T, expanded to first order).
// C12 averages sigma_yy and sigma_zz. Errors: the block errors, independent runs.
struct MdElastic {
  Elastic c, err;
  double S = 0;
};
MdElastic md_elastic(const MdSystem& sys, double T, double e, int blocks, int steps) {
  const Stress xp = md_stress(sys, e, 0, T, blocks, steps, 101), xm = md_stress(sys, -e, 0, T, blocks, steps, 202);
  const Stress sp = md_stress(sys, 0, e, T, blocks, steps, 303), sm = md_stress(sys, 0, -e, T, blocks, steps, 404);
  MdElastic r;
  // p0 from the shear runs' trace (first-order unchanged by a shear).
  const double p0 = (sp.p[0] + sp.p[1] + sp.p[2] + sm.p[0] + sm.p[1] + sm.p[2]) / 6;
  r.S = -p0;
  r.c.C11 = -(xp.p[0] - xm.p[0]) / (2 * e);
  r.c.C12 = -(xp.p[1] + xp.p[2] - xm.p[1] - xm.p[2]) / (4 * e) + r.S;
  r.c.C44 = -(sp.p[3] - sm.p[3]) / (2 * e) - r.S / 2;
  auto q = [](double a, double b) { return std::sqrt(a * a + b * b); };
  r.err.C11 = q(xp.err[0], xm.err[0]) / (2 * e);
  r.err.C12 = q(q(xp.err[1], xp.err[2]) / std::sqrt(2.0), q(xm.err[1], xm.err[2]) / std::sqrt(2.0)) / (2 * e);
  r.err.C44 = q(sp.err[3], sm.err[3]) / (2 * e);
  return r;
}
}  // namespace

// The MD estimator above at T = 0 (static LAMMPS stresses at strains +-1e-4) equals the T = 0
// body's C11, C12, C44 (cg-body's analytic force constants) to 1e-6: this checks the conversion
// from stress derivatives to the body's energy convention, stress terms included (the crystal
// at density 1.0 is under tension S = 3.39). Central differences: O(e^2) ~ 1e-8 relative.
TEST(body_Tdep, MdElasticEstimatorAtZeroTemperatureIsTheBodys) {
  const MdElastic md = md_elastic(MdSystem{}, 0.0, 1e-4, 0, 0);
  const auto ref = cg::testing::run_lammps([] {
    auto c = fcc(4, "atomic");
    c.push_back("pair_style lj/cut 2.5");
    c.push_back("pair_coeff * * 1.0 1.0");
    return c;
  }());
  AtomSet a;
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 1.0);
  a.species = ref.type;
  a.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  const Elastic b = body_constants(build_body(a));
  std::printf("T=0 MD estimator C11 %.6f C12 %.6f C44 %.6f (S %.4f) | body %.6f %.6f %.6f\n", md.c.C11, md.c.C12,
              md.c.C44, md.S, b.C11, b.C12, b.C44);
  EXPECT_NEAR(md.c.C11, b.C11, 1e-6 * b.C11);
  EXPECT_NEAR(md.c.C12, b.C12, 1e-6 * b.C11);
  EXPECT_NEAR(md.c.C44, b.C44, 1e-6 * b.C11);
}

namespace {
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

// cg-dispersion's fluctuation spectrum (modal estimator) of an fcc trajectory at the
// commensurate points of the default fcc path, averaged over the star of each wave vector: a
// point operation g of the crystal maps an equilibrium configuration u(R) to the equally likely
// g u(g^-1 R), so <w(gq) w(gq)^H> = g <w(q) w(q)^H> g^T (monatomic lattice, w the mass-weighted
// normal coordinates), and the same for the velocities' K. The 48 images of the path are
// analysed in one pass (trajectory_modes on the path "image 0 | image 1 | ..."), and per point
// and jackknife block G(q) = (1/48) sum_g g^T G(gq) g, K likewise, enter the modal estimator.
// `raw` (if given) receives the spectrum of image 0 alone (the unaveraged estimate).
dispersion::Curve star_averaged_spectrum(const std::string& traj, double a, int blocks,
                                         dispersion::Curve* raw = nullptr) {
  const auto ops = cubic_operations();
  const std::string base = dispersion::default_path("fcc");
  dispersion::PathSpec ps;
  ps.lattice = "fcc";
  ps.a = a;
  std::string text;
  for (std::size_t o = 0; o < ops.size(); ++o) {
    auto name = [&](const std::string& l) { return o == 0 || l == "G" ? l : l + "_" + std::to_string(o); };
    if (o > 0) {
      text += '|';
      for (const auto& pt : dispersion::named_points("fcc")) ps.points[name(pt.label)] = ops[o] * pt.reduced;
    }
    std::string label;
    for (const char c : base) {
      if (c != '-' && c != '|') {
        label += c;
        continue;
      }
      text += name(label) + c;
      label.clear();
    }
    text += name(label);
  }
  ps.path = text;
  const dispersion::BrillouinPath path(ps);
  dispersion::TrajectoryOptions to;
  to.blocks = blocks;
  const dispersion::TrajectoryModes all = dispersion::trajectory_modes(traj, path, to, false);
  dispersion::PathSpec ps0;
  ps0.lattice = "fcc";
  ps0.a = a;
  const int seg0 = static_cast<int>(dispersion::BrillouinPath(ps0).segments().size());
  dispersion::TrajectoryModes star = all;
  star.points.clear();
  for (const auto& p : all.points)
    if (p.segment < seg0) star.points.push_back(p);
  const std::size_t n0 = star.points.size();
  for (std::size_t b = 0; b < all.G.size(); ++b) {
    star.G[b].resize(n0);
    star.K[b].resize(n0);
  }
  if (raw) *raw = dispersion::fluctuation_curve(star, "modal");
  for (std::size_t p = 0; p < n0; ++p) {
    for (std::size_t b = 0; b < all.G.size(); ++b) star.G[b][p].setZero(), star.K[b][p].setZero();
    for (const auto& g : ops) {
      const Eigen::Vector3d gq = g * star.points[p].q;
      std::size_t j = 0;
      while (j < all.points.size() && (all.points[j].q - gq).norm() > 1e-9 * gq.norm()) ++j;
      if (j == all.points.size()) throw Error("star_averaged_spectrum: image of a path point not found");
      const Eigen::Matrix3cd gc = g.cast<std::complex<double>>();
      for (std::size_t b = 0; b < all.G.size(); ++b) {
        star.G[b][p] += gc.transpose() * all.G[b][j] * gc / static_cast<double>(ops.size());
        star.K[b][p] += gc.transpose() * all.K[b][j] * gc / static_cast<double>(ops.size());
      }
    }
  }
  return dispersion::fluctuation_curve(star, "modal");
}

// The largest relative deviation of the body's Bloch frequencies from a spectrum's, sorted per
// point, over every point and branch; `error`: the spectrum's largest relative jackknife error.
double max_deviation(const Body& b, const dispersion::Curve& md, double* error = nullptr) {
  dispersion::BodyLatticeOptions bo;
  bo.class_tolerance = 0.3;  // nodes at sampled mean positions, as cg-dispersion matches T > 0 bodies
  const dispersion::Curve bc = dispersion::solve_bands(dispersion::body_force_constants(b, bo), md.points, false);
  double worst = 0;
  if (error) *error = 0;
  for (std::size_t p = 0; p < md.points.size(); ++p) {
    std::vector<std::pair<double, double>> wm;
    std::vector<double> wb;
    for (std::size_t k = 0; k < md.nbranch; ++k) wm.push_back({md.w(p, k), md.omega_error[p * md.nbranch + k]});
    for (std::size_t k = 0; k < bc.nbranch; ++k) wb.push_back(bc.w(p, k));
    std::sort(wm.begin(), wm.end());
    std::sort(wb.begin(), wb.end());
    for (std::size_t k = 0; k < wm.size(); ++k) {
      if (wm[k].first <= 1e-6) continue;
      worst = std::max(worst, std::abs(wb[k] - wm[k].first) / wm[k].first);
      if (error) *error = std::max(*error, wm[k].second / wm[k].first);
    }
  }
  return worst;
}

// The cg-md specs of the tdep tests: fcc LJ at density 1.0 (lj/cut 2.5; Langevin, damping 1,
// step 0.005, a frame every 20 steps), by default the comparisons' 4x4x4 cells, 2000 + 20000
// steps, seed 777, run.forces = true; and EAM Cu (Cu_u3) at the T = 0 lattice constant, 4x4x4
// cells, Langevin, run.forces = true (temperature substituted).
struct LjRun {
  double T = 0.1;
  int cells = 4;
  long equilibration = 2000, production = 20000, seed = 777;
  bool forces = true;
};
std::string lj_spec(const LjRun& r) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
density = 1.0
replicate = [%d, %d, %d]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
cutoff = 2.5
[run]
temperature = %#.17g
ensemble = "langevin"
damping = 1.0
timestep = 0.005
equilibration_steps = %ld
production_steps = %ld
sample_every = 20
seed = %ld
forces = %s
)",
                r.cells, r.cells, r.cells, r.T, r.equilibration, r.production, r.seed, r.forces ? "true" : "false");
  return buf;
}
const char* const kCuSpec = R"(units = "metal"
masses = [63.55]
[lattice]
style = "fcc"
constant = 3.615
replicate = [4, 4, 4]
[potential]
style = "eam"
file = "Cu_u3.eam"
[run]
temperature = %#.17g
ensemble = "langevin"
timestep = 0.002
damping = 1.0
equilibration_steps = 2000
production_steps = 10000
sample_every = 10
seed = 2718
forces = true
)";
std::string spec_at(const char* format, double T) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, format, T);
  return buf;
}
// cg-md -c dir/md.toml -o traj (the spec written first).
cg::testing::RunResult run_md(const cg::testing::TempDir& d, const std::string& spec, const std::string& traj) {
  d.write("md.toml", spec);
  return cg::testing::run(cg::testing::tool("cg-md").string() + " -q -c " + (d / "md.toml").string() + " -o " + traj);
}
MdSystem copper() {
  MdSystem cu;
  cu.units = "metal";
  cu.a = 3.615;
  cu.pair = {"pair_style eam", "pair_coeff * * /usr/share/lammps/potentials/Cu_u3.eam"};
  cu.mass = 63.55;
  cu.timestep = 0.002;
  cu.damping = 0.1;
  cu.nktv2p = units("metal").nktv2p;
  return cu;
}

struct TdepVsMd {
  Elastic body;
  MdElastic md;
  double temperature = 0, dispersion = 0, dispersion_error = 0, dispersion_raw = 0;
};
// cg-md (fcc LJ 4x4x4, density 1.0, Langevin damping 1 at T, run.forces, 1001 frames) ->
// cg-body model = tdep; the MD's elastic constants at T (md_elastic); the largest relative
// deviation of the body's Bloch frequencies from the MD's fluctuation spectrum (modal).
TdepVsMd tdep_vs_md(double T) {
  cg::testing::TempDir d;
  TdepVsMd out;
  const std::string traj = (d / "traj.h5").string(), body = (d / "body.h5").string();
  auto r = run_md(d, lj_spec({T}), traj);
  EXPECT_EQ(r.status, 0) << r.err;
  r = cg::testing::run(cg::testing::tool("cg-body").string() + " -q " + traj + " --set model=tdep -o " + body);
  EXPECT_EQ(r.status, 0) << r.err;
  if (r.status != 0) return out;
  const Body b = read_body(body);
  out.temperature = b.temperature;
  out.body = body_constants(b);
  out.md = md_elastic(MdSystem{}, T, 0.01, 20, 2000);
  dispersion::Curve raw;
  const dispersion::Curve md_curve = star_averaged_spectrum(traj, kA, 8, &raw);
  out.dispersion = max_deviation(b, md_curve, &out.dispersion_error);
  out.dispersion_raw = max_deviation(b, raw);
  std::printf(
      "T %.3f: tdep body C11 %.3f C12 %.3f C44 %.3f | MD %.3f +- %.3f, %.3f +- %.3f, %.3f +- %.3f (S %.3f) | "
      "dispersion vs MD fluctuation (star-averaged): max relative deviation %.4f (MD error <= %.4f; "
      "single-q MD: %.4f)\n",
      T, out.body.C11, out.body.C12, out.body.C44, out.md.c.C11, out.md.err.C11, out.md.c.C12, out.md.err.C12,
      out.md.c.C44, out.md.err.C44, out.md.S, out.dispersion, out.dispersion_error, out.dispersion_raw);
  return out;
}
}  // namespace

// fcc LJ at T* = 0.1, density 1.0, 256 atoms: cg-md (Langevin, damping 1, run.forces = true,
// 1001 frames over 100 time units) -> cg-body model = "tdep" -> body.h5. Its C11, C12, C44 against
// the MD crystal's isothermal constants at the same T and density (four NVT runs at +-1 % strain,
// 20 blocks of 2000 steps each; block errors asserted below 1 %): within 3 % (the issue's bound;
// measured -0.9 %, -0.5 %, -0.3 % with the state term, against MD errors of 0.5 %, 0.9 %, 0.2 %). The body reports
// the trajectory's temperature. Dispersion: the tdep body's Bloch frequencies against the MD's own
// fluctuation spectrum (cg-dispersion's modal estimator, same trajectory) at the 25 commensurate
// points of the fcc path of the 4x4x4 supercell, every branch: within 2 % (the issue's bound).
// The reference is averaged over the star of each wave vector (star_averaged_spectrum): at a
// single q the MD's modal frequencies scatter by ~1 % (jackknife), and the largest of 75 such
// deviations was 2.7 % (the two degenerate [100] TA modes at q = X/4 came out 3.3 % apart); the
// star average uses the 6..48 equivalent waves the same run holds and leaves a max of 1.3 %
// (a 4x longer run: 0.46 %, so the fit's range and symmetry cost less than 0.5 %). The
// reference's own jackknife errors are asserted below 1 % (measured at most 0.79 %), so that
// 2 % is at least two error bars of its worst point.
TEST(body_Tdep, FccLjAtTemperatureMatchesTheMd) {
  const TdepVsMd t = tdep_vs_md(0.1);
  EXPECT_NEAR(t.temperature, 0.1, 0.005);  // mean of 1001 frames' temperature (256 atoms: ~1 %)
  const MdElastic& md = t.md;
  EXPECT_LT(md.err.C11, 0.01 * md.c.C11);
  EXPECT_LT(md.err.C12, 0.01 * md.c.C12);
  EXPECT_LT(md.err.C44, 0.01 * md.c.C44);
  EXPECT_NEAR(t.body.C11, md.c.C11, 0.03 * md.c.C11);
  EXPECT_NEAR(t.body.C12, md.c.C12, 0.03 * md.c.C12);
  EXPECT_NEAR(t.body.C44, md.c.C44, 0.03 * md.c.C44);
  EXPECT_LT(t.dispersion_error, 0.01);
  EXPECT_LT(t.dispersion, 0.02);
}

namespace {
// The cubic long-wave moduli a linear-bond body carries: with A_ijkl = d^2W/dF_ij dF_kl (per
// reference volume), the acoustic tensor rho v^2 = A_ijkl n_j n_l sees A_xxxx ([100] L), A_xyxy
// ([100] T) and A_xxyy + A_xyyx ([110]). A linear-bond body has A_xxyy = A_xyyx (its bonds enter
// as C_ik R_j R_l), so its C12 (= A_xxyy) and symmetric C44 (= (A_xyxy + A_xyyx)/2) obey a
// Cauchy-like relation that an EAM crystal does not; the three wave moduli it can match.
struct WaveModuli {
  double L100, T100, X110;  // A_xxxx, A_xyxy, A_xxyy + A_xyyx
};
WaveModuli body_waves(const Body& b) {
  const auto c = elastic_tensor(b);
  return {c(0, 0), c(1, 1), c(0, 4) + c(1, 3)};
}
// The MD's, from its C11, C12, C44 (md_elastic's convention) and mean stress S (hydrostatic,
// rotation invariance: A_xyxy = C44 + S/2, A_xyyx = C44 - S/2, A_xxyy = C12); errors combined
// in quadrature, S's own (the mean of six stress components over two runs) neglected.
WaveModuli md_waves(const MdElastic& m, WaveModuli* err) {
  *err = {m.err.C11, m.err.C44, std::hypot(m.err.C12, m.err.C44)};
  return {m.c.C11, m.c.C44 + m.S / 2, m.c.C12 + m.c.C44 - m.S / 2};
}
}  // namespace

// Cu (EAM, Cu_u3) at 300 K, 256 atoms at the T = 0 lattice constant 3.615 A: cg-md (Langevin,
// damping 1 ps, run.forces = true, 1001 frames over 20 ps) -> cg-body (auto: tdep, with the state
// term) against the MD crystal's isothermal constants at the same T and volume (four Langevin
// NVT runs at +-1 % strain, 10 blocks of 1000 steps = 20 ps each; block errors asserted below
// 1 %): C11, C12, C44 one by one and the three cubic wave moduli (WaveModuli), all within 3 % (the
// issue's bound; measured C11 -0.7 %, C12 -0.5 %, C44 +0.2 %, waves -0.7 %, +0.2 %, -0.2 %, MD
// errors 0.4 %, 0.5 %, 0.3 %). The bonds alone obey a Cauchy-like A_xxyy = A_xyyx and put C12 at
// (C12 + C44 - S/2)/2 of the crystal (97.8 against 121.4 GPa, -19 %); the state term
// (cg/body/state.hpp), fitted from the bonds and the trajectory's mean stress S, restores C12 and
// C44 without touching the waves (docs/theory.md §3.4, §9.1). Shown to fail without it
// (state_term = false: C12 -19 %).
TEST(body_Tdep, CopperEamAt300KMatchesTheMd) {
  cg::testing::TempDir d;
  const std::string traj = (d / "traj.h5").string(), body = (d / "body.h5").string();
  auto r = run_md(d, spec_at(kCuSpec, 300), traj);
  ASSERT_EQ(r.status, 0) << r.err;
  r = cg::testing::run(cg::testing::tool("cg-body").string() + " -q " + traj + " -o " + body);
  ASSERT_EQ(r.status, 0) << r.err;
  const Body b = read_body(body);
  EXPECT_NEAR(b.temperature, 300, 15);  // mean of 1001 frames (256 atoms: ~1 %)
  const MdElastic md = md_elastic(copper(), 300, 0.01, 10, 1000);
  WaveModuli e;
  const WaveModuli w = md_waves(md, &e), bw = body_waves(b);
  const Elastic bc = body_constants(b);
  const double gpa = 160.21766208;  // eV/A^3
  std::printf(
      "Cu 300 K [GPa]: tdep body C11 %.1f C12 %.1f C44 %.1f | MD %.1f +- %.1f, %.1f +- %.1f, %.1f +- %.1f (S %.2f)\n"
      "  waves A_xxxx A_xyxy A_xxyy+A_xyyx: body %.1f %.1f %.1f | MD %.1f +- %.1f, %.1f +- %.1f, %.1f +- %.1f\n",
      gpa * bc.C11, gpa * bc.C12, gpa * bc.C44, gpa * md.c.C11, gpa * md.err.C11, gpa * md.c.C12, gpa * md.err.C12,
      gpa * md.c.C44, gpa * md.err.C44, gpa * md.S, gpa * bw.L100, gpa * bw.T100, gpa * bw.X110, gpa * w.L100,
      gpa * e.L100, gpa * w.T100, gpa * e.T100, gpa * w.X110, gpa * e.X110);
  EXPECT_LT(e.L100, 0.01 * w.L100);
  EXPECT_LT(e.T100, 0.01 * w.T100);
  EXPECT_LT(e.X110, 0.01 * w.X110);
  EXPECT_NEAR(bw.L100, w.L100, 0.03 * w.L100);
  EXPECT_NEAR(bw.T100, w.T100, 0.03 * w.T100);
  EXPECT_NEAR(bw.X110, w.X110, 0.03 * w.X110);
  EXPECT_TRUE(b.state);
  EXPECT_NEAR(bc.C11, md.c.C11, 0.03 * md.c.C11);
  EXPECT_NEAR(bc.C12, md.c.C12, 0.03 * md.c.C12);
  EXPECT_NEAR(bc.C44, md.c.C44, 0.03 * md.c.C44);
}

namespace {
// A small H5MD trajectory of fcc LJ (3x3x3 cells) with random displacements of 0.02, no forces
// (cg-body evaluates them from the recorded potential), `frames` frames.
void write_displaced(const std::filesystem::path& p, int frames, bool nan_force = false) {
  TrajectoryMeta m;
  m.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n";
  const int n = 3;
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::vector<double> x0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis) {
          x0.insert(x0.end(), {(i + b[0]) * kA, (j + b[1]) * kA, (k + b[2]) * kA});
          m.id.push_back(static_cast<std::int64_t>(m.id.size()) + 1);
          m.species.push_back(1);
          m.mass.push_back(1.0);
        }
  io::H5mdOptions opt;
  opt.velocities = false;
  opt.thermo = true;
  opt.forces = nan_force;
  io::H5mdWriter w(p, m, opt);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-0.02, 0.02);
  for (int t = 0; t < frames; ++t) {
    Frame f;
    f.step = t;
    f.box.len = {n * kA, n * kA, n * kA};
    for (double v : x0) f.x.push_back(v + U(rng));
    f.image.assign(f.x.size(), 0);
    if (nan_force) {
      f.f.assign(f.x.size(), 0.0);
      f.f[7] = std::nan("");
    }
    f.has_thermo = true;
    f.thermo.temperature = 0.01;
    w.append(f);
  }
  w.finish(io::Provenance{});
}
}  // namespace

// cg-body's tdep path as a tool: forces evaluated from the recorded potential when the trajectory
// has none (/force_constants@forces = "potential"), the temperature from the frames; bad input is
// one error line with no output: an unknown model (exit 2), a cutoff reaching half the box width
// (exit 2), a NaN cutoff (exit 2), a non-finite force (exit 1), a single frame (exit 1).
TEST(body_Tdep, ToolEvaluatesMissingForcesAndRefusesBadInput) {
  cg::testing::TempDir d;
  write_displaced(d / "traj.h5", 12);
  write_displaced(d / "nan.h5", 3, true);
  write_displaced(d / "one.h5", 1);
  const std::string tool = cg::testing::tool("cg-body").string() + " -q ";
  auto r = cg::testing::run(tool + (d / "traj.h5").string() + " -o " + (d / "body.h5").string());  // auto -> tdep
  ASSERT_EQ(r.status, 0) << r.err;
  {
    auto f = h5::File::open_read(d / "body.h5");
    EXPECT_EQ(f.root().attr_string("forces", "force_constants"), "potential");
    EXPECT_NEAR(f.root().attr_double("temperature"), 0.01, 1e-12);
  }
  auto bad = [&](const std::string& args, int status, const std::string& needle) {
    const auto out = d / "bad.h5";
    const auto res = cg::testing::run(tool + args + " -o " + out.string());
    EXPECT_EQ(res.status, status) << args << "\n" << res.err;
    EXPECT_EQ(cg::testing::count_lines(res.err), 1) << res.err;
    EXPECT_NE(res.err.find(needle), std::string::npos) << res.err;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  };
  const std::string traj = (d / "traj.h5").string();
  bad(traj + " --set model=tdpe", 2, "model");
  bad(traj + " --set model=tdep --set tdep.cutoff=2.5", 2, "half the box width");
  bad(traj + " --set model=tdep --set tdep.cutoff=nan", 2, "tdep.cutoff");
  bad((d / "nan.h5").string() + " --set model=tdep --set tdep.cutoff=2.0", 1, "non-finite");
  bad((d / "one.h5").string() + " --set model=tdep", 1, "at least 2 frames");
}

// A harmonic chain is exact at every temperature: 16 atoms 1 apart along x (box 16 x 4 x 4)
// joined by zero-rest-length springs (LAMMPS bond_style harmonic, K = 25, r0 = 0: E = K r^2, so
// the force is exactly linear in all three displacement components; a finite rest length would
// make the transverse forces nonlinear), Langevin MD at T = 1e-3, 0.1, 1 and 3 (rms
// displacements 0.005 to 0.25 of the spacing), 400 frames each, forces from fix store/force
// (without the thermostat's). The forces are exactly -sum_R Phi(R) (u_j - u_i) with
// Phi(+-a x) = -2K I; displacements from the sampled mean positions differ from those from the
// lattice by a constant per atom, which is orthogonal to the fit's regressors (they sum to zero
// over the frames), so the fit returns -2K I at every T to round-off: bound 1e-12 of 2K
// (measured <= 8e-15), and the tdep body's bond tensor is 2K I/V^2. (At T = 10, rms 0.5, the
// sampled means of 400 frames no longer form a lattice within tdep.tolerance: a limit of the
// mean-position lattice, which the fit refuses with an error, not of the fit.)
TEST(body_Tdep, HarmonicChainIsExactAtEveryTemperature) {
  const double K = 25;
  for (const double T : {1e-3, 0.1, 1.0, 3.0}) {
    Lmp l;
    for (const char* c :
         {"units lj", "atom_style bond", "atom_modify map array sort 0 0", "boundary p p p",
          "region box block 0 16 0 4 0 4", "create_box 1 box bond/types 1 extra/bond/per/atom 2", "mass 1 1.0"})
      l.cmd(c);
    for (int i = 0; i < 16; ++i) l.cmd("create_atoms 1 single " + std::to_string(i + 0.5) + " 2 2");
    l.cmd("pair_style zero 1.5");
    l.cmd("pair_coeff * *");
    l.cmd("bond_style harmonic");
    l.cmd("bond_coeff 1 " + std::to_string(K) + " 0.0");
    l.cmd("special_bonds lj/coul 0 1 1");
    l.cmd("create_bonds many all all 1 0.9 1.1");
    char buf[256];
    std::snprintf(buf, sizeof buf, "velocity all create %.17g 5 dist gaussian mom yes rot no", T);
    l.cmd(buf);
    l.cmd("fix 0 all store/force");  // the springs' forces, before Langevin adds its own
    l.cmd("fix 1 all nve");
    std::snprintf(buf, sizeof buf, "fix 2 all langevin %.17g %.17g 1.0 9 zero yes", T, T);
    l.cmd(buf);
    l.cmd("timestep 0.01");
    l.cmd("run 1000");
    const std::vector<double> x0 = [] {
      std::vector<double> v;
      for (int i = 0; i < 16; ++i) v.insert(v.end(), {i + 0.5, 2.0, 2.0});
      return v;
    }();
    ForceSamples s;
    const double len[3] = {16, 4, 4};
    for (int t = 0; t < 400; ++t) {
      l.cmd("run 20");
      const std::vector<double> x = l.gather("x");
      std::vector<double> f(x.size());
      lammps_gather(l.h, const_cast<char*>("f_0"), 1, 3, f.data());
      for (std::size_t k = 0; k < x.size(); ++k) {
        const double L = len[k % 3], d = x[k] - x0[k];
        s.u.push_back(d - L * std::round(d / L));  // displacement from the site (|u| << L / 2)
      }
      s.f.insert(s.f.end(), f.begin(), f.end());
      ++s.frames;
    }
    // Displacements from the sampled means, as read_force_samples takes them.
    const std::size_t n3 = x0.size();
    AtomSet& a = s.atoms;
    a.box.len = {16, 4, 4};
    a.mean = x0;
    for (std::size_t t = 0; t < s.frames; ++t)
      for (std::size_t k = 0; k < n3; ++k) a.mean[k] += s.u[t * n3 + k] / static_cast<double>(s.frames);
    a.covariance.assign(3 * n3, 0.0);
    for (std::size_t t = 0; t < s.frames; ++t)
      for (std::size_t k = 0; k < n3; ++k) {
        s.u[t * n3 + k] -= a.mean[k] - x0[k];
        a.covariance[9 * (k / 3) + 4 * (k % 3)] += s.u[t * n3 + k] * s.u[t * n3 + k] / static_cast<double>(s.frames);
      }
    a.mass.assign(16, 1.0);
    a.species.assign(16, 1);
    a.potential = "style='lj/cut'\nepsilon=0.0\nsigma=1.0\ncutoff=1.0\n";  // inert: the bonds come from the forces
    TdepOptions o;
    o.cutoff = 1.5;  // the nearest neighbours +-a x only (half box width 2)
    const TdepFit fit = fit_force_constants(s, o);
    ASSERT_EQ(fit.R.size(), 2u);
    double worst = 0;
    for (const auto& P : fit.Phi)
      worst = std::max(worst, (P + 2 * K * Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff());
    const Body b = build_tdep_body(s.atoms, fit, T);
    const double V = b.volume[0];
    double worst_c = 0;
    for (std::size_t k = 0; k < b.nbonds(); ++k)
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q)
          worst_c = std::max(worst_c, std::abs(b.C[9 * k + 3 * p + q] - (p == q ? 2 * K / (V * V) : 0.0)));
    std::printf("chain T %g: rms u_x %.4f, max |Phi + 2K I| / 2K = %.2e, bond tensor %.2e\n", T,
                std::sqrt(a.covariance[0]), worst / (2 * K), worst_c * V * V / (2 * K));
    EXPECT_LT(worst, 1e-12 * 2 * K) << "T = " << T;
    EXPECT_LT(worst_c, 1e-12 * 2 * K / (V * V)) << "T = " << T;
  }
}

// T -> 0 through the tools: cg-md (fcc LJ 4x4x4, density 1.0, lj/cut 2.5, Langevin at
// T* = 1e-14, run.forces = true, 101 frames) -> cg-body with the default model (auto: tdep at
// T > 0) equals cg-body's T = 0 body of the perfect lattice: C11, C12, C44 to 1e-6 of C11. The
// rms displacement is ~1e-8: the cubic force terms enter the fit through sampled third moments,
// ~ (Psi u / Phi) / sqrt(frames) ~ 1e-8 relative, the quartic ones as u^2; positions and forces
// are stored in double (force round-off ~1e-16 against forces ~1e-6). The MD's fifth shell at
// 2.510 stays outside lj/cut's 2.5 at these amplitudes, as in the T = 0 body.
TEST(body_Tdep, ZeroTemperatureLimitOfTheToolsIsTheZeroTemperatureBody) {
  cg::testing::TempDir d;
  const std::string traj = (d / "traj.h5").string(), body = (d / "body.h5").string();
  auto r = run_md(d, lj_spec({1e-14, 4, 1000, 2000, 31, true}), traj);
  ASSERT_EQ(r.status, 0) << r.err;
  r = cg::testing::run(cg::testing::tool("cg-body").string() + " -q " + traj + " -o " + body);
  ASSERT_EQ(r.status, 0) << r.err;
  {
    auto f = h5::File::open_read(body);
    EXPECT_EQ(f.root().attr_string("model", "force_constants"), "tdep");
  }
  const Body td = read_body(body);
  const auto ref = cg::testing::run_lammps([] {
    auto c = fcc(4, "atomic");
    c.push_back("pair_style lj/cut 2.5");
    c.push_back("pair_coeff * * 1.0 1.0");
    return c;
  }());
  AtomSet a;
  a.box = ref.box;
  a.mean = ref.x;
  a.covariance.assign(9 * ref.natoms(), 0.0);
  a.mass.assign(ref.natoms(), 1.0);
  a.species = ref.type;
  a.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.5\n";
  const Elastic t0 = body_constants(build_body(a)), t = body_constants(td);
  std::printf("T -> 0 tools: tdep body C11 %.9f C12 %.9f C44 %.9f | T = 0 body %.9f %.9f %.9f | T %.3g\n", t.C11, t.C12,
              t.C44, t0.C11, t0.C12, t0.C44, td.temperature);
  EXPECT_GT(td.temperature, 0);
  EXPECT_NEAR(t.C11, t0.C11, 1e-6 * t0.C11);
  EXPECT_NEAR(t.C12, t0.C12, 1e-6 * t0.C11);
  EXPECT_NEAR(t.C44, t0.C44, 1e-6 * t0.C11);
}

namespace {
// One block of the comparison table: cg-md at T -> the T = 0 body (cg-body's on the perfect
// lattice: the mean positions rounded to the fcc sites), the statistical body (cg-density ->
// cg-body model = statistical; pair potentials only: cg-body refuses EAM at T > 0, it has no
// thermal average of the embedding term), the tdep body (cg-body, auto) and the MD (md_elastic,
// `blocks` x `steps` per strain); markdown rows of C11, C12, C44 and the wave moduli A_xyxy,
// A_xxyy + A_xyyx, times `scale`, and the tdep body's largest dispersion deviation from the
// star-averaged MD spectrum.
void table_block(const std::string& name, const std::string& spec, const MdSystem& sys, double T, int blocks, int steps,
                 double scale, bool statistical) {
  cg::testing::TempDir d;
  d.write("md.toml", spec);
  const std::string traj = (d / "traj.h5").string(), tdep = (d / "tdep.h5").string(),
                    dens = (d / "density.h5").string(), stat = (d / "stat.h5").string();
  const std::string bin = cg::testing::tool("cg-md").parent_path().string() + "/";
  std::vector<std::string> cmds = {bin + "cg-md -q -c " + (d / "md.toml").string() + " -o " + traj,
                                   bin + "cg-body -q " + traj + " -o " + tdep};
  if (statistical) {
    cmds.push_back(bin + "cg-density -q " + traj + " --set fields.stress=false --set fields.kinetic=false -o " + dens);
    cmds.push_back(bin + "cg-body -q " + dens + " --trajectory " + traj + " --set model=statistical -o " + stat);
  }
  for (const std::string& c : cmds) {
    const auto r = cg::testing::run(c);
    ASSERT_EQ(r.status, 0) << c << "\n" << r.err;
  }
  const Body td = read_body(tdep);
  AtomSet a;
  a.units = td.units;
  a.box = td.box;
  a.mean = td.x;
  for (double& x : a.mean) x = 0.5 * sys.a * std::round(x / (0.5 * sys.a));
  a.covariance.assign(9 * td.nodes(), 0.0);
  a.mass = td.mass;
  a.species = td.species;
  a.potential = td.potential;
  const Body t0 = build_body(a);
  const MdElastic md = md_elastic(sys, T, 0.01, blocks, steps);
  WaveModuli e;
  const WaveModuli mw = md_waves(md, &e);
  auto row = [&](const std::string& what, const Body& b) {
    const Elastic c = body_constants(b);
    const WaveModuli w = body_waves(b);
    auto pc = [](double x, double ref) { return 100 * (x / ref - 1); };
    std::printf("| %s | %g | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %+.1f / %+.1f / %+.1f | %+.1f / %+.1f / %+.1f |\n",
                name.c_str(), T, what.c_str(), scale * c.C11, scale * c.C12, scale * c.C44, scale * w.T100,
                scale * w.X110, pc(c.C11, md.c.C11), pc(c.C12, md.c.C12), pc(c.C44, md.c.C44), pc(w.L100, mw.L100),
                pc(w.T100, mw.T100), pc(w.X110, mw.X110));
  };
  row("T = 0 body", t0);
  if (statistical)
    row("statistical body", read_body(stat));
  else
    std::printf("| %s | %g | statistical body | (cg-body: no thermal average of EAM) | | | | | | |\n", name.c_str(), T);
  row("tdep body", td);
  std::printf("| %s | %g | MD | %.2f ± %.2f | %.2f ± %.2f | %.2f ± %.2f | %.2f ± %.2f | %.2f ± %.2f | | |\n",
              name.c_str(), T, scale * md.c.C11, scale * md.err.C11, scale * md.c.C12, scale * md.err.C12,
              scale * md.c.C44, scale * md.err.C44, scale * mw.T100, scale * e.T100, scale * mw.X110, scale * e.X110);
  double err = 0;
  const double dev = max_deviation(td, star_averaged_spectrum(traj, sys.a, 8), &err);
  std::printf("dispersion %s T %g: tdep body vs star-averaged MD spectrum, max deviation %.4f (MD error <= %.4f)\n",
              name.c_str(), T, dev, err);
}
}  // namespace

// Characterization (not run by ctest; benchmarks/body/tdep_table.sh, which prints the header):
// the table of docs/benchmarks-body.md, fcc LJ at T* = 0.05, 0.1, 0.2 (MD 20 blocks x 2000
// steps per strain) and EAM Cu at 150, 300, 600 K (10 blocks x 1000 steps; GPa).
TEST(body_Tdep, DISABLED_ComparisonTableLj) {
  for (const double T : {0.05, 0.1, 0.2}) table_block("fcc LJ", lj_spec({T}), MdSystem{}, T, 20, 2000, 1.0, true);
}
TEST(body_Tdep, DISABLED_ComparisonTableCu) {
  for (const double T : {150.0, 300.0, 600.0})
    table_block("Cu EAM", spec_at(kCuSpec, T), copper(), T, 10, 1000, 160.21766208, false);
}

// The trajectory's mean stress, the state term's reference stress for tdep bodies: from LAMMPS'
// recorded pressure tensor ("thermo"), and, for the same frames written without thermo, from
// the potential's virial plus sum m v v^T / V ("potential"): the same quantity computed two
// ways, equal to 1e-9 of the mean normal stress (round-off of LAMMPS' thermo output and of the
// sums). Without the velocities' anisotropic part (N k_B T / V instead) the frames' kinetic
// fluctuations would leave ~3e-3: the check sees that. fcc LJ 3x3x3 at T* = 0.1, density 1.0
// (S ~ +2.6, tension).
TEST(body_Tdep, TrajectoryStressFromThermoEqualsTheVirial) {
  cg::testing::TempDir d;
  const auto traj = d / "traj.h5", bare = d / "bare.h5";
  auto r = run_md(d, lj_spec({0.1, 3, 200, 400, 99, false}), traj.string());
  ASSERT_EQ(r.status, 0) << r.err;
  std::string src;
  const Eigen::Matrix3d thermo = trajectory_stress(traj, 0, nullptr, &src);
  EXPECT_EQ(src, "thermo");
  {
    io::H5mdReader in(traj);
    io::H5mdOptions opt;
    opt.velocities = true;
    opt.thermo = false;
    io::H5mdWriter w(bare, in.meta(), opt);
    for (std::size_t k = 0; k < in.frames(); ++k) {
      Frame f = in.frame(k);
      f.has_thermo = false;
      w.append(f);
    }
    w.finish(io::Provenance{});
  }
  const auto pot = potential::make_potential_from_toml(io::H5mdReader(traj).meta().potential, "test");
  const Eigen::Matrix3d virial = trajectory_stress(bare, 0, pot.get(), &src);
  EXPECT_EQ(src, "potential");
  const double S = thermo.trace() / 3;
  std::printf("mean stress: thermo %.6f, virial + kinetic %.6f (S %.4f)\n", thermo(0, 0), virial(0, 0), S);
  EXPECT_GT(S, 1.0);  // tension at this density
  EXPECT_LT((thermo - virial).cwiseAbs().maxCoeff(), 1e-9 * std::abs(S)) << thermo << "\nvs\n" << virial;
  EXPECT_EQ(trajectory_stress(bare, 0, nullptr, &src), Eigen::Matrix3d::Zero());
  EXPECT_EQ(src, "none");
}
