// LAMMPS PERI decks with peri/lps or peri/pmb fitted to the elastic constants of a body's bonds,
// checked by LAMMPS itself: the exported deck's energies under homogeneous strains give the
// fitted bulk modulus and the predicted elastic constants of the exported model.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "cg/core/error.hpp"
#include "cg/export/peri.hpp"
#include "export_util.hpp"
#include "support/testing.hpp"

namespace ex = cg::exporter;
namespace et = cg::exporter::test;
namespace t = cg::testing;

namespace {

// The exported deck in LAMMPS up to its dynamics, a first run (PERI's reference state), then
// `strain` commands: LAMMPS' energy and pressure tensor there.
t::LammpsRef peri_run(const t::TempDir& dir, const std::vector<std::string>& strain) {
  std::vector<std::string> c;
  std::ifstream in(dir / "in.pd");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("read_data", 0) == 0) line = "read_data " + (dir / "body.data").string();
    if (line.rfind("fix", 0) == 0) break;
    if (line.empty() || line[0] == '#') continue;
    c.push_back(line);
  }
  c.push_back("run 0");
  c.insert(c.end(), strain.begin(), strain.end());
  return t::run_lammps(c);
}

// y = x + H x for every atom: periodic boxes with the box (change_box, diagonal H only), free
// bodies by setting the positions.
std::vector<std::string> deform(const Eigen::Matrix3d& H, bool periodic) {
  char b[256];
  if (periodic) {
    std::snprintf(b, sizeof b, "change_box all x scale %.17g y scale %.17g z scale %.17g remap", 1 + H(0, 0),
                  1 + H(1, 1), 1 + H(2, 2));
    return {b};
  }
  std::vector<std::string> c;
  for (int r = 0; r < 3; ++r) {
    std::snprintf(b, sizeof b, "variable d%c atom %c+(%.17g)*x+(%.17g)*y+(%.17g)*z", "xyz"[r], "xyz"[r], H(r, 0),
                  H(r, 1), H(r, 2));
    c.push_back(b);
  }
  c.push_back("set group all x v_dx y v_dy z v_dz");
  return c;
}

cg::body::Body crystal(bool periodic) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, 0.0, 1, periodic), et::kLjPair));
  return cg::body::build_body(et::atoms_of(ref, et::kLj));
}

ex::PeriFit export_to(const cg::body::Body& b, const ex::PeriOptions& o, const t::TempDir& dir) {
  const ex::PeriFit fit = ex::fit_peri(b, o);
  ex::OutputSet out(dir.path());
  ex::write_peri(b, o, fit, out, "# test\n");
  out.commit();
  return fit;
}

// U/V = 1/2 c_ijkl H_ij H_kl.
double quad(const Eigen::Matrix<double, 9, 9>& c, const Eigen::Matrix3d& H) {
  Eigen::Matrix<double, 9, 1> h;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h(3 * i + j) = H(i, j);
  return 0.5 * h.dot(c * h);
}

// The exported model's stress for a small homogeneous deformation H, from LAMMPS' forces: its
// virial. With y = (1 + H) x, dU/dH_ab = -sum_i F_ia x_ib = -P_ab V_box (LAMMPS' pressure tensor
// of a static body, box volume V_box), the model's prediction V_body (c : H)_ab. Returns the
// largest difference of the six components (odd part of +H and -H, which removes O(e^2)) relative
// to the largest predicted component.
double stress_deviation(const cg::body::Body& b, const ex::PeriFit& fit, const t::TempDir& dir,
                        const Eigen::Matrix3d& H) {
  const bool per = b.box.periodic[0];
  const auto lp = peri_run(dir, deform(H, per)), lm = peri_run(dir, deform(-H, per));
  Eigen::Matrix<double, 9, 1> h;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h(3 * i + j) = H(i, j);
  const Eigen::Matrix<double, 9, 1> T = fit.model_tensor * h * b.total_volume();
  static constexpr int kIdx[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
  double dev = 0, scale = 0;
  for (int k = 0; k < 6; ++k) {
    const int a = kIdx[k][0], c = kIdx[k][1];
    const double pred = 0.5 * (T(3 * a + c) + T(3 * c + a));
    const double lmp = 0.5 * (-lp.p[static_cast<std::size_t>(k)] * lp.box.volume() +
                              lm.p[static_cast<std::size_t>(k)] * lm.box.volume());
    dev = std::max(dev, std::abs(lmp - pred));
    scale = std::max(scale, std::abs(pred));
  }
  return dev / scale;
}

// LAMMPS' strain energy per volume (V x pe: pe sums the energy densities W_i; uniform node
// volume V) for +H and -H, averaged, over the model's 1/2 c_ijkl H_ij H_kl. (peri/pmb only: LAMMPS
// tallies half of peri/lps' deviatoric energy.)
double energy_ratio(const cg::body::Body& b, const ex::PeriFit& fit, const t::TempDir& dir, const Eigen::Matrix3d& H) {
  const bool per = b.box.periodic[0];
  const double u = 0.5 * b.volume[0] * (peri_run(dir, deform(H, per)).pe + peri_run(dir, deform(-H, per)).pe);
  return u / b.total_volume() / quad(fit.model_tensor, H);
}

Eigen::Matrix3d strain(int kind, double e) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  if (kind == 0) H = e * Eigen::Matrix3d::Identity();  // dilatation: K
  if (kind == 1) {
    H(0, 0) = e;
    H(1, 1) = -e;
  }                            // C11 - C12
  if (kind == 2) H(0, 1) = e;  // C44 (simple shear)
  return H;
}

}  // namespace

// peri/pmb fitted ("discrete") to the periodic fcc LJ body's bulk modulus at its horizon (2.5
// sigma, lattice spacing V^(1/3) = 0.976): LAMMPS' energies and stresses under a dilatation and
// diag(e, -e, 0) are the predicted model tensor's, whose bulk modulus is the body's; the simple
// shear on the free crystal (affinely displaced atoms; LAMMPS PERI under a tilted box gave 5%
// less energy than any model, not used). Measured (e = 1e-4): energies and stresses to 2e-13
// (dilatation, exact) and 5e-9 (shears: the O(e^2) remainder); tolerance 1e-7. The continuum
// formula c = 18 K/(pi delta^4) gives this discrete body a bulk modulus 0.924 of K (measured;
// checked in LAMMPS the same way).
TEST(exportPeri, PmbDiscreteFitGivesTheBodysBulkModulusInLammps) {
  const auto body = crystal(true);
  ex::PeriOptions o;
  o.model = "pmb";
  t::TempDir dir;
  const ex::PeriFit fit = export_to(body, o, dir);
  EXPECT_EQ(fit.style, "peri/pmb");
  EXPECT_NEAR(fit.model_K / fit.K, 1.0, 1e-12);
  for (int k = 0; k < 2; ++k) {
    const double r = energy_ratio(body, fit, dir, strain(k, 1e-4)),
                 d = stress_deviation(body, fit, dir, strain(k, 1e-4));
    std::printf("PMB strain %d: energy LAMMPS / model %.15g, stress deviation %.3g\n", k, r, d);
    EXPECT_NEAR(r, 1.0, 1e-7) << "strain " << k;
    EXPECT_LT(d, 1e-7) << "strain " << k;
  }
  {
    const auto free = crystal(false);
    t::TempDir df;
    const ex::PeriFit ff = export_to(free, o, df);
    const double r = energy_ratio(free, ff, df, strain(2, 1e-4)), d = stress_deviation(free, ff, df, strain(2, 1e-4));
    std::printf("PMB free body simple shear: energy LAMMPS / model %.15g, stress deviation %.3g\n", r, d);
    EXPECT_NEAR(r, 1.0, 1e-7);
    EXPECT_LT(d, 1e-7);
  }
  o.fit = "continuum";
  t::TempDir d2;
  const ex::PeriFit cont = export_to(body, o, d2);
  EXPECT_NEAR(cont.c, 18 * fit.K / (M_PI * std::pow(2.5, 4)), 1e-12 * cont.c);
  const double d = stress_deviation(body, cont, d2, strain(0, 1e-4));
  std::printf("PMB continuum: model K / K %.6g, stress deviation %.3g\n", cont.model_K / cont.K, d);
  EXPECT_LT(d, 1e-7);
  EXPECT_NEAR(cont.model_K / cont.K, 0.924, 0.002);
}

// peri/lps fitted ("discrete") to a free (non-periodic) fcc LJ body: its surface nodes' families
// are cut, the fit solves for K_lps, G_lps with the model's Voigt K, G equal to the body's. LAMMPS
// stresses of affinely displaced atoms against the predicted model tensor: measured 1e-9
// (tolerance 1e-7).
TEST(exportPeri, LpsDiscreteFitOnAFreeBodyInLammps) {
  const auto body = crystal(false);
  t::TempDir dir;
  const ex::PeriFit fit = export_to(body, {}, dir);
  EXPECT_EQ(fit.style, "peri/lps");
  EXPECT_NEAR(fit.model_K / fit.K, 1.0, 1e-12);
  EXPECT_NEAR(fit.model_G / fit.G, 1.0, 1e-12);
  EXPECT_NEAR(fit.lps_K / fit.K, 1.0, 1e-12);  // LPS' dilatation term is exact node by node
  std::printf("LPS free body: K %.8g G %.8g -> lps K %.8g G %.8g\n", fit.K, fit.G, fit.lps_K, fit.lps_G);
  for (int k = 0; k < 3; ++k) {
    const double d = stress_deviation(body, fit, dir, strain(k, 1e-4));
    std::printf("LPS strain %d: stress deviation %.3g\n", k, d);
    EXPECT_LT(d, 1e-7) << "strain " << k;
  }
}

// A periodic body with peri/lps is refused (LAMMPS' weighted volume ignores the periodic image),
// as are 1D/2D bodies (LAMMPS PERI is 3D) and bodies without bonds.
TEST(exportPeri, Refusals) {
  auto body = crystal(true);
  body.source = "per.h5";
  try {
    ex::fit_peri(body);
    ADD_FAILURE();
  } catch (const cg::Error& e) {
    EXPECT_NE(std::string(e.what()).find("per.h5: PERI export: peri/lps in a periodic box"), std::string::npos)
        << e.what();
  }
  ex::PeriOptions pmb;
  pmb.model = "pmb";
  auto flat = body;
  flat.dimension = 2;
  EXPECT_THROW(ex::fit_peri(flat, pmb), cg::Error);
  pmb.horizon = 0.5;  // below the lattice spacing
  EXPECT_THROW(ex::fit_peri(body, pmb), cg::UsageError);
}
