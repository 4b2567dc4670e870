#include "cg/export/peri.hpp"

#include <unistd.h>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/pd/bonds.hpp"
#include "cg/pd/run.hpp"
#include "cg/pd/simulation.hpp"
#include "cg/rescale/rescale.hpp"

namespace cg::exporter {
namespace {

using body::Body;
using Tensor = Eigen::Matrix<double, 9, 9>;

void check(const Body& b, const PeriOptions& o) {
  if (o.model != "lps" && o.model != "pmb") throw UsageError("model: must be 'lps' or 'pmb'");
  if (o.fit != "discrete" && o.fit != "continuum") throw UsageError("fit: must be 'discrete' or 'continuum'");
  if (!(std::isfinite(o.horizon) && o.horizon >= 0)) throw UsageError("horizon: must be a finite length >= 0");
  if (!(std::isfinite(o.lattice_spacing) && o.lattice_spacing >= 0))
    throw UsageError("lattice_spacing: must be a finite length >= 0");
  if (!(o.s00 > 0) || !(std::isfinite(o.alpha) && o.alpha >= 0))
    throw UsageError("s00 must be > 0 and alpha finite and >= 0");
  if (!(std::isfinite(o.dt) && o.dt >= 0) || o.steps < 0 || o.thermo_every < 0)
    throw UsageError("dt, steps and thermo_every must be finite and >= 0");
  if (b.dimension != 3)
    throw Error(b.source + ": PERI export: LAMMPS PERI is 3D, the body is " + std::to_string(b.dimension) + "D");
  if (!b.has_bonds() || b.nbonds() == 0)
    throw Error(b.source + ": PERI export: the body has no bonds to fit the moduli to");
  if (b.box.triclinic()) throw Error(b.source + ": PERI export: triclinic boxes are not exported");
  if (o.model == "lps" && (b.box.periodic[0] || b.box.periodic[1] || b.box.periodic[2]))
    throw Error(
        b.source +
        ": PERI export: peri/lps in a periodic box is wrong in LAMMPS (29 Sep 2021, the OS package: fix PERI_NEIGH "
        "sums the weighted volume m without the minimum image, so every bond across the boundary counts with the box "
        "length; "
        "measured bulk modulus 0.49 of the fitted); use model = \"pmb\" or a non-periodic body");
}

// The body's nodes with lc set, no bonds (the PD engine builds LAMMPS' family from the horizon).
Body nodes_only(const Body& b, double lc) {
  Body n = b;
  n.offsets.clear();
  n.partner.clear();
  n.zeta.clear();
  n.f0.clear();
  n.C.clear();
  n.family_of_bond.clear();
  n.lattice_spacing = lc;
  return n;
}

// The bond vectors of LAMMPS' family (reference positions, minimum image), stored once.
struct Family {
  pd::Bonds bonds;
  std::vector<Eigen::Vector3d> e;  // unit vectors, per stored bond
  std::vector<double> beta;
};

Family family_of(const Body& n, double delta) {
  Family f;
  f.bonds = pd::build_bonds(n, delta);
  const pd::Periodicity per = pd::periodicity(n.box);
  const double half_lc = 0.5 * n.lattice_spacing;
  for (std::size_t i = 0; i < n.nodes(); ++i)
    for (auto q = static_cast<std::size_t>(f.bonds.offsets[i]); q < static_cast<std::size_t>(f.bonds.offsets[i + 1]);
         ++q) {
      const auto j = static_cast<std::size_t>(f.bonds.partner[q]);
      double d[3] = {n.x[3 * j] - n.x[3 * i], n.x[3 * j + 1] - n.x[3 * i + 1], n.x[3 * j + 2] - n.x[3 * i + 2]};
      per.apply(d[0], d[1], d[2]);
      f.e.push_back(Eigen::Vector3d(d[0], d[1], d[2]).normalized());
      f.beta.push_back(pd::partial_volume_scale(f.bonds.length(q), delta, half_lc));
    }
  return f;
}

// t += w P (x) P, P = e e^T (as 9x9 over index pairs (ij), (kl)).
void add_pp(Tensor& t, const Eigen::Vector3d& e, double w) {
  Eigen::Matrix<double, 9, 1> p;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p(3 * i + j) = e[i] * e[j];
  t.noalias() += w * p * p.transpose();
}
Eigen::Matrix<double, 9, 1> flat(const Eigen::Matrix3d& m) {
  Eigen::Matrix<double, 9, 1> p;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p(3 * i + j) = m(i, j);
  return p;
}

// PMB with c = 1.
Tensor pmb_tensor(const Body& n, const Family& f) {
  Tensor t = Tensor::Zero();
  for (std::size_t i = 0; i < n.nodes(); ++i)
    for (auto q = static_cast<std::size_t>(f.bonds.offsets[i]); q < static_cast<std::size_t>(f.bonds.offsets[i + 1]);
         ++q) {
      const auto j = static_cast<std::size_t>(f.bonds.partner[q]);
      add_pp(t, f.e[q], f.bonds.length(q) * f.beta[q] * n.volume[i] * n.volume[j]);
    }
  return t / n.total_volume();
}

// LPS tensors per unit K (A) and per unit G (B): c = K A + G B.
std::pair<Tensor, Tensor> lps_tensors(const Body& n, const Family& f) {
  const std::size_t N = n.nodes();
  std::vector<double> m(N, 0.0);
  std::vector<Eigen::Matrix3d> M(N, Eigen::Matrix3d::Zero());
  auto ends = [&](auto&& fn) {
    for (std::size_t i = 0; i < N; ++i)
      for (auto q = static_cast<std::size_t>(f.bonds.offsets[i]); q < static_cast<std::size_t>(f.bonds.offsets[i + 1]);
           ++q) {
        const auto j = static_cast<std::size_t>(f.bonds.partner[q]);
        const double r0 = f.bonds.length(q), w = 1.0 / r0;  // LAMMPS' influence function 1/|xi|
        fn(i, q, w * r0 * r0 * n.volume[j] * f.beta[q]);
        fn(j, q, w * r0 * r0 * n.volume[i] * f.beta[q]);
      }
  };
  ends([&](std::size_t i, std::size_t q, double a) {
    m[i] += a;
    M[i] += a * f.e[q] * f.e[q].transpose();
  });
  Tensor A = Tensor::Zero(), B = Tensor::Zero();
  const double V = n.total_volume();
  ends([&](std::size_t i, std::size_t q, double a) { add_pp(B, f.e[q], 15 * a * n.volume[i] / (m[i] * V)); });
  for (std::size_t i = 0; i < N; ++i) {
    if (!(m[i] > 0))
      throw Error(n.source + ": PERI export: node " + std::to_string(n.node_id(i)) +
                  " has no bonds within the horizon");
    const auto p = flat(M[i]);
    A.noalias() += (9 * n.volume[i] / (m[i] * m[i] * V)) * p * p.transpose();
    B.noalias() -=
        (15 * n.volume[i] / (m[i] * m[i] * V)) * p * p.transpose();  // sum a (P - N)(P - N) = sum a P P - M M / m
  }
  return {A, B};
}

std::unique_ptr<pd::Model> model_of(const PeriFit& f, const PeriOptions& o) {
  const pd::Failure fail{o.s00, o.alpha};
  if (f.style == "peri/pmb") return pd::make_pmb(f.c, f.horizon, fail);
  return pd::make_lps(f.lps_K, f.lps_G, f.horizon, fail, true);
}

std::array<double, 3> cubic(const Tensor& c) {
  auto cs = [&](int i, int j, int k, int l) {
    return 0.25 *
           (c(3 * i + j, 3 * k + l) + c(3 * j + i, 3 * k + l) + c(3 * i + j, 3 * l + k) + c(3 * j + i, 3 * l + k));
  };
  return {(cs(0, 0, 0, 0) + cs(1, 1, 1, 1) + cs(2, 2, 2, 2)) / 3,
          (cs(0, 0, 1, 1) + cs(0, 0, 2, 2) + cs(1, 1, 2, 2)) / 3,
          (cs(1, 2, 1, 2) + cs(0, 2, 0, 2) + cs(0, 1, 0, 1)) / 3};
}

// A private folder for cg::pd::export_lammps, removed with its contents when done.
struct ScratchDir {
  std::filesystem::path path;
  ScratchDir() {
    static int count = 0;
    path = std::filesystem::temp_directory_path() /
           ("cg-export-" + std::to_string(::getpid()) + "-" + std::to_string(count++));
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

// Copies `from` to `to`, inserting `header` after the first `after` lines.
void copy_with_header(const std::filesystem::path& from, const std::filesystem::path& to, const std::string& header,
                      int after) {
  std::ifstream in(from);
  std::ofstream out(to);
  if (!in || !out) throw Error(to.string() + ": cannot write");
  std::string line;
  for (int k = 0; k < after && std::getline(in, line); ++k) out << line << '\n';
  out << header;
  while (std::getline(in, line)) out << line << '\n';
  check_written(out, to);
}

}  // namespace

double voigt_bulk(const Tensor& c) {
  double s = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s += c(4 * i, 4 * j);
  return s / 9;
}
double voigt_shear(const Tensor& c) {
  double s = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s += c(3 * i + j, 3 * i + j);
  return (s - 3 * voigt_bulk(c)) / 10;
}

PeriFit fit_peri(const Body& b, const PeriOptions& o) {
  check(b, o);
  PeriFit f;
  f.fit = o.fit;
  f.style = o.model == "pmb" ? "peri/pmb" : "peri/lps";
  f.horizon = o.horizon > 0 ? o.horizon : b.horizon;
  if (!(std::isfinite(f.horizon) && f.horizon > 0))
    throw Error(b.source + ": PERI export: the body's horizon " + num(f.horizon) + " is not a positive length");
  f.lattice_spacing = o.lattice_spacing > 0 ? o.lattice_spacing : b.spacing();
  if (!(f.horizon > f.lattice_spacing))
    throw UsageError("horizon: " + num(f.horizon) + " must exceed the lattice spacing " + num(f.lattice_spacing));
  const auto p = rescale::pd_parameters(b);
  f.K = p.K;
  f.G = p.G;
  f.body_tensor = body::elastic_tensor(b);
  if (!(f.K > 0) || !(f.G > 0) || !std::isfinite(f.K + f.G))
    throw Error(b.source + ": PERI export: the bonds' Voigt moduli K = " + num(f.K) + ", G = " + num(f.G) +
                " are not positive");
  const Body n = nodes_only(b, f.lattice_spacing);
  const Family fam = family_of(n, f.horizon);
  f.bonds = fam.bonds.size();
  const double d4 = std::pow(f.horizon, 4);
  if (f.style == "peri/pmb") {
    const Tensor unit = pmb_tensor(n, fam);
    f.c = o.fit == "discrete" ? f.K / voigt_bulk(unit) : 18 * f.K / (std::numbers::pi * d4);
    f.model_tensor = f.c * unit;
  } else {
    const auto [A, B] = lps_tensors(n, fam);
    if (o.fit == "discrete") {
      Eigen::Matrix2d S;
      S << voigt_bulk(A), voigt_bulk(B), voigt_shear(A), voigt_shear(B);
      const Eigen::Vector2d kg = S.colPivHouseholderQr().solve(Eigen::Vector2d(f.K, f.G));
      f.lps_K = kg[0];
      f.lps_G = kg[1];
    } else {
      f.lps_K = f.K;
      f.lps_G = f.G;
    }
    f.model_tensor = f.lps_K * A + f.lps_G * B;
  }
  f.model_K = voigt_bulk(f.model_tensor);
  f.model_G = voigt_shear(f.model_tensor);
  pd::Options so;
  so.dt = 1;
  f.stable_dt = pd::Simulation(n, model_of(f, o), so).stable_dt();
  return f;
}

void write_peri(const Body& b, const PeriOptions& o, const PeriFit& f, OutputSet& out, const std::string& header) {
  pd::Options so;
  so.dt = o.dt > 0 ? o.dt : 0.5 * f.stable_dt;
  const std::int64_t thermo = o.thermo_every > 0 ? o.thermo_every : std::max<std::int64_t>(1, o.steps / 10);
  const pd::Simulation sim(nodes_only(b, f.lattice_spacing), model_of(f, o), so);
  const ScratchDir tmp;
  pd::export_lammps(sim, o.steps, thermo, tmp.path);
  std::string fitted;
  std::istringstream lines(f.text());
  for (std::string line; std::getline(lines, line);) fitted += "# " + line + "\n";
  copy_with_header(tmp.path / "body.data", out.add("body.data"), header + fitted, 1);
  copy_with_header(tmp.path / "in.pd", out.add("in.pd"), header + fitted, 0);
}

std::string PeriFit::text() const {
  std::ostringstream o;
  o.precision(8);
  const auto cb = cubic(body_tensor), cm = cubic(model_tensor);
  o << "fitted " << style << " (fit " << fit << ") at horizon " << horizon << ", lattice spacing " << lattice_spacing
    << " (delta/lc " << horizon / lattice_spacing << "), " << bonds << " bonds\n";
  if (style == "peri/pmb")
    o << "coefficient c = " << c << "\n";
  else
    o << "coefficients K = " << lps_K << ", G = " << lps_G << "\n";
  o << "body's bonds: K = " << K << ", G = " << G << ", C11 C12 C44 = " << cb[0] << ' ' << cb[1] << ' ' << cb[2]
    << "\n";
  o << "exported model on these nodes: K = " << model_K << " (" << (model_K - K) / K << "), G = " << model_G << " ("
    << (model_G - G) / G << "), C11 C12 C44 = " << cm[0] << ' ' << cm[1] << ' ' << cm[2] << "\n";
  o << "stable time step estimate " << stable_dt << "\n";
  return o.str();
}

}  // namespace cg::exporter
