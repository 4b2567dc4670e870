// EAM bodies: the multibody energy is kept (T = 0, vs LAMMPS), and the linearized bonds from the
// analytic force constants give the exact harmonic energy of every periodic displacement field
// and the atomistic long-wave acoustic tensor (sound speeds).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cg/body/body.hpp"
#include "cg/body/state.hpp"
#include "cg/potential/evaluate.hpp"
#include "cg/potential/neighbours.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
using namespace cg::body;

namespace {
const std::string kFile = "/usr/share/lammps/potentials/Cu_u3.eam";
const std::string kToml = "style='eam'\nfile='" + kFile + "'\n";

struct Fixture {
  cg::testing::LammpsRef ref;
  AtomSet atoms;
  Body body;
};

Fixture make(int cells) {
  Fixture f;
  auto c = cg::testing::fcc_commands("metal", 3.615, cells, 0, 0, 0, 0);
  c.push_back("pair_style eam");
  c.push_back("pair_coeff * * " + kFile);
  f.ref = cg::testing::run_lammps(c);
  f.atoms.units = "metal";
  f.atoms.box = f.ref.box;
  f.atoms.mean = f.ref.x;
  f.atoms.covariance.assign(9 * f.ref.natoms(), 0.0);
  f.atoms.mass.assign(f.ref.natoms(), 63.546);
  f.atoms.species = f.ref.type;
  f.atoms.potential = kToml;
  f.body = build_body(f.atoms);
  return f;
}

double eam_energy(const Fixture& f, const std::vector<double>& x) {
  auto pot = potential::make_potential_from_toml(kToml, "test");
  return potential::evaluate(*pot, potential::build_neighbours(f.atoms.box, x, pot->cutoff()), f.atoms.species).energy;
}
}  // namespace

TEST(body_Eam, EnergyIsLammpsAndHarmonicEnergyOfDisplacementsIsExact) {
  const Fixture f = make(3);
  EXPECT_TRUE(f.body.embedded);
  EXPECT_NEAR(f.body.horizon, 2 * 4.95, 1e-9);  // force constants reach twice the cutoff
  // T = 0: the body's energy is the EAM energy (1e-12 relative vs LAMMPS).
  EXPECT_NEAR(homogeneous_energy(f.body, Eigen::Matrix3d::Identity()), f.ref.pe, 1e-12 * std::abs(f.ref.pe));
  // Random periodic displacement u: E(x + t u) second difference / 2 vs the bond quadratic form
  //   1/2 sum_I V_I sum_J V_J 1/2 eta^T C eta,  eta = u_J - u_I.
  // t = 1e-3 A with Richardson: truncation ~1e-10, round-off ~1e-16 * 380 eV / 1e-6 ~ 4e-8 eV
  // against E2 ~ 0.1 eV: 1e-6 relative.
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> du(f.atoms.mean.size());
  for (auto& v : du) v = u(rng);
  auto E = [&](double t) {
    std::vector<double> x = f.atoms.mean;
    for (std::size_t i = 0; i < x.size(); ++i) x[i] += t * du[i];
    return eam_energy(f, x);
  };
  auto D = [&](double t) { return (E(t) - 2 * E(0) + E(-t)) / (t * t); };
  const double fd = 0.5 * (4 * D(5e-4) - D(1e-3)) / 3;
  const Body& b = f.body;
  double E2 = 0;
  for (std::size_t i = 0; i < b.nodes(); ++i)
    for (auto k = static_cast<std::size_t>(b.offsets[i]); k < static_cast<std::size_t>(b.offsets[i + 1]); ++k) {
      const auto j = static_cast<std::size_t>(b.partner[k]);
      const Eigen::Vector3d eta(du[3 * j] - du[3 * i], du[3 * j + 1] - du[3 * i + 1], du[3 * j + 2] - du[3 * i + 2]);
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> C(&b.C[9 * k]);
      E2 += 0.25 * b.volume[i] * b.volume[j] * eta.dot(C * eta);
    }
  EXPECT_NEAR(E2, fd, 1e-6 * std::abs(fd));
  // Without the embedding (F'') terms the result would be far off: the test can fail.
  EXPECT_GT(std::abs(fd), 0);
}

// Long waves: the acoustic tensor Gamma_ik(n) = sum_jl c_ijkl n_j n_l of the bond model equals
// the atomistic one from finite-strain EAM energies (1e-6), for several directions n; with the
// state term (cg/body/state.hpp) so does the whole elastic tensor.
TEST(body_Eam, AcousticTensorAndElasticTensorEqualAtomistic) {
  const Fixture f = make(3);
  const auto cb = elastic_tensor(f.body);
  const double V = f.atoms.box.volume();
  auto W = [&](const Eigen::Matrix3d& H) {
    // Energies are rotation invariant: deform by R of I + H = QR (LAMMPS boxes are upper triangular).
    Eigen::HouseholderQR<Eigen::Matrix3d> qr(Eigen::Matrix3d::Identity() + H);
    Eigen::Matrix3d R = qr.matrixQR().triangularView<Eigen::Upper>();
    for (int i = 0; i < 3; ++i)
      if (R(i, i) < 0) R.row(i) *= -1;
    std::vector<double> x(f.atoms.mean.size());
    for (std::size_t i = 0; i < x.size() / 3; ++i) {
      const Eigen::Vector3d y =
          R * Eigen::Vector3d(f.atoms.mean[3 * i], f.atoms.mean[3 * i + 1], f.atoms.mean[3 * i + 2]);
      for (int c = 0; c < 3; ++c) x[3 * i + c] = y[c];
    }
    Box box = Box::from_h(R * f.atoms.box.h(), f.atoms.box.lo);
    auto pot = potential::make_potential_from_toml(kToml, "test");
    return potential::evaluate(*pot, potential::build_neighbours(box, x, pot->cutoff()), f.atoms.species).energy / V;
  };
  // c_ijkl by central differences (step 2e-3, Richardson) of W(H).
  Eigen::Matrix<double, 9, 9> ca;
  const double e = 2e-3;
  auto d2 = [&](int p, int q) {
    auto D = [&](double h) {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero(), B = Eigen::Matrix3d::Zero();
      A(p / 3, p % 3) = h;
      B(q / 3, q % 3) = h;
      return (W(A + B) - W(A - B) - W(B - A) + W(-A - B)) / (4 * h * h);
    };
    return (4 * D(e / 2) - D(e)) / 3;
  };
  for (int p = 0; p < 9; ++p)
    for (int q = p; q < 9; ++q) ca(p, q) = ca(q, p) = d2(p, q);
  for (const Eigen::Vector3d& n :
       {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0).normalized(), Eigen::Vector3d(1, 1, 1).normalized(),
        Eigen::Vector3d(0.3, -0.5, 0.8).normalized()}) {
    Eigen::Matrix3d Gb = Eigen::Matrix3d::Zero(), Ga = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k)
        for (int j = 0; j < 3; ++j)
          for (int l = 0; l < 3; ++l) {
            Gb(i, k) += cb(3 * i + j, 3 * k + l) * n[j] * n[l];
            Ga(i, k) += ca(3 * i + j, 3 * k + l) * n[j] * n[l];
          }
    EXPECT_LT((Gb - Ga).cwiseAbs().maxCoeff(), 1e-6 * Ga.cwiseAbs().maxCoeff()) << "n = " << n.transpose() << "\n"
                                                                                << Gb << "\nvs\n"
                                                                                << Ga;
  }
  // The whole tensor, not only its acoustic part: bonds plus the state term equal the EAM
  // crystal's d^2 W / dH dH in all 81 components (1e-6 of the largest: the finite differences'
  // truncation and round-off, as above). The bonds alone miss it by the Cauchy discrepancy
  // C12 - C44 of EAM copper (about 20 % of c): the check can fail.
  const double scale = ca.cwiseAbs().maxCoeff();
  const auto bonds = bond_elastic_tensor(f.body);
  std::printf("EAM: max |c - c_atomistic| / max |c| = %.3e (bonds alone %.3e)\n",
              (cb - ca).cwiseAbs().maxCoeff() / scale, (bonds - ca).cwiseAbs().maxCoeff() / scale);
  EXPECT_TRUE(f.body.state);
  EXPECT_LT((cb - ca).cwiseAbs().maxCoeff(), 1e-6 * scale) << cb << "\nvs\n" << ca;
  EXPECT_GT((bonds - ca).cwiseAbs().maxCoeff(), 0.1 * scale);
}
