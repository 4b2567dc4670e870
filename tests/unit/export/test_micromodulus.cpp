// PD micromodulus tables: the CSV alone gives back every homogeneous linear energy of the body
// (against cg::body::linear_homogeneous_energy, summed from the body's own arrays), and the
// central micromodulus of a T = 0 pair body is the analytic r phi''(r) / (V_I V_J).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "cg/core/error.hpp"
#include "cg/export/micromodulus.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "export_util.hpp"
#include "support/testing.hpp"

namespace ex = cg::exporter;
namespace et = cg::exporter::test;
namespace t = cg::testing;

namespace {

// The CSV's numeric rows (comment lines and the column line skipped), columns by name.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  double at(std::size_t r, const std::string& c) const {
    for (std::size_t k = 0; k < columns.size(); ++k)
      if (columns[k] == c) return rows[r][k];
    throw std::runtime_error("no column " + c);
  }
};

Csv read_csv(const std::string& text) {
  Csv c;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (c.columns.empty()) {
      c.columns = f;
      continue;
    }
    std::vector<double> v;
    for (const auto& x : f) v.push_back(std::stod(x));
    c.rows.push_back(v);
  }
  return c;
}

Csv classes_csv(const cg::body::Body& b) {
  std::ostringstream o;
  ex::write_micromodulus_classes(o, b, ex::micromodulus_classes(b), "# test\n");
  return read_csv(o.str());
}

// U_lin(H) = 1/2 sum_rows count V_I V_J [f0 . H xi + 1/2 (H xi)^T C (H xi)] from the CSV alone.
double csv_energy(const Csv& c, const Eigen::Matrix3d& H) {
  double U = 0;
  for (std::size_t r = 0; r < c.rows.size(); ++r) {
    const Eigen::Vector3d xi(c.at(r, "xi_x"), c.at(r, "xi_y"), c.at(r, "xi_z"));
    const Eigen::Vector3d f0(c.at(r, "f0_x"), c.at(r, "f0_y"), c.at(r, "f0_z"));
    const Eigen::Matrix3d C = cg::body::sym_from6(
        {c.at(r, "C_xx"), c.at(r, "C_yy"), c.at(r, "C_zz"), c.at(r, "C_xy"), c.at(r, "C_xz"), c.at(r, "C_yz")});
    const Eigen::Vector3d eta = H * xi;
    U += 0.5 * c.at(r, "count") * c.at(r, "volume_i") * c.at(r, "volume_j") * (f0.dot(eta) + 0.5 * eta.dot(C * eta));
  }
  return U;
}

// Largest relative difference over random displacement gradients.
double energy_check(const cg::body::Body& b, const Csv& c) {
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  double worst = 0;
  for (int k = 0; k < 5; ++k) {
    Eigen::Matrix3d H;
    for (int i = 0; i < 9; ++i) H(i / 3, i % 3) = u(g);
    const double ref = cg::body::linear_homogeneous_energy(b, H);
    worst = std::max(worst, std::abs(csv_energy(c, H) - ref) / std::abs(ref));
  }
  return worst;
}

cg::body::Body lj_body(double jitter) {
  const auto ref = t::run_lammps(et::plus(et::fcc(4, jitter), et::kLjPair));
  return cg::body::build_body(et::atoms_of(ref, et::kLj));
}

}  // namespace

// A perfect periodic crystal: one class per bond vector (78 within the 2.5 sigma cutoff), each
// held by every node; C = (phi'' e e^T + phi'/r (1 - e e^T)) / V^2, c = r phi''(r) / V^2
// (analytic LJ derivatives; 1e-12). The linear energies from the CSV agree with the body's to
// 1e-12 (measured 4e-14: the file's 17 digits and the class means; jittered and grid bodies below
// 6e-14 and 1e-14).
TEST(exportMicromodulus, PerfectCrystalClassesAreTheAnalyticBonds) {
  const auto b = lj_body(0.0);
  const Csv c = classes_csv(b);
  ASSERT_EQ(c.rows.size(), 78u);
  const double V = b.volume[0];
  for (std::size_t r = 0; r < c.rows.size(); ++r) {
    EXPECT_EQ(c.at(r, "count"), static_cast<double>(b.nodes()));
    const double l = c.at(r, "length"), s6 = std::pow(1 / l, 6);
    const double d1 = 4 * (-12 * s6 * s6 + 6 * s6) / l, d2 = 4 * (156 * s6 * s6 - 42 * s6) / (l * l);
    EXPECT_NEAR(c.at(r, "c"), l * d2 / (V * V), 1e-12 * std::abs(l * d2 / (V * V)));
    const Eigen::Vector3d e = Eigen::Vector3d(c.at(r, "xi_x"), c.at(r, "xi_y"), c.at(r, "xi_z")) / l;
    const Eigen::Matrix3d C =
        (d2 * e * e.transpose() + d1 / l * (Eigen::Matrix3d::Identity() - e * e.transpose())) / (V * V);
    EXPECT_NEAR(c.at(r, "C_xy"), C(0, 1), 1e-12 * C.norm());
    EXPECT_NEAR(c.at(r, "C_zz"), C(2, 2), 1e-12 * C.norm());
    EXPECT_NEAR(c.at(r, "f0_x"), d1 * e[0] / (V * V), 1e-12 * std::abs(d1) / (V * V));
  }
  std::printf("perfect: energy %.3g\n", energy_check(b, c));
  EXPECT_LT(energy_check(b, c), 1e-12);
}

// Radial shells of the perfect crystal: the five fcc shells within 2.5 sigma with 12, 6, 24,
// 12, 24 entries per node and the analytic c (every direction of a shell has the same c for a
// pair potential).
TEST(exportMicromodulus, ShellsOfThePerfectCrystal) {
  const auto b = lj_body(0.0);
  const auto s = ex::micromodulus_shells(b);
  ASSERT_EQ(s.size(), 5u);
  const std::size_t per[5] = {12, 6, 24, 12, 24};
  const double V = b.volume[0];
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(s[k].count, per[k] * b.nodes());
    const double l = s[k].length, s6 = std::pow(1 / l, 6), d2 = 4 * (156 * s6 * s6 - 42 * s6) / (l * l);
    EXPECT_NEAR(s[k].c_mean, l * d2 / (V * V), 1e-12 * std::abs(l * d2 / (V * V)));
    EXPECT_NEAR(s[k].c_max - s[k].c_min, 0.0, 1e-12 * std::abs(s[k].c_mean));
    EXPECT_NEAR(s[k].vv, static_cast<double>(s[k].count) * V * V, 1e-9 * s[k].vv);
  }
}

// The CSV gives back the linear energies of bodies of every kind: a jittered atomistic body
// (every entry its own class) and a homogenized grid body (non-central, possibly negative C).
TEST(exportMicromodulus, CsvGivesTheLinearEnergiesOfEveryBody) {
  const auto jit = lj_body(0.05);
  const Csv cj = classes_csv(jit);
  EXPECT_GT(cj.rows.size(), jit.nbonds() / 2);
  std::printf("jittered: %zu classes, energy %.3g\n", cj.rows.size(), energy_check(jit, cj));
  EXPECT_LT(energy_check(jit, cj), 1e-12);
  const auto perfect = lj_body(0.0);
  cg::homogenize::Weighting phi("cubic_spline", {et::kA / 2, et::kA / 2, et::kA / 2}, 3);
  cg::homogenize::HomogenizeOptions opt;
  opt.spacing = {et::kA, et::kA, et::kA};
  const auto grid = cg::homogenize::homogenize_body(perfect, phi, opt);
  const Csv cg_ = classes_csv(grid);
  EXPECT_LT(cg_.rows.size(), 200u);  // a periodic grid: one class per grid vector
  std::printf("grid: %zu classes, energy %.3g\n", cg_.rows.size(), energy_check(grid, cg_));
  EXPECT_LT(energy_check(grid, cg_), 1e-12);
}
