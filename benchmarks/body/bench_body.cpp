// Benchmarks of cg-body and cg-homogenize (run with benchmarks/body/run.sh): body construction
// cost versus atoms x partners, FFT homogenization of a 256^3 grid, memory per bond, and a thermal
// body against its MD trajectory (CG_BENCH_TRAJ). Results are printed as CSV-like lines
// "bench,<name>,<key>=<value>,...". Usage: bench_body [name...] (default: all).
#include <cstring>
#include <functional>
#include <string>
#include <utility>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "cg/body/body.hpp"
#include "cg/homogenize/homogenize.hpp"
#include "cg/io/h5md.hpp"

using namespace cg;
using namespace cg::body;

namespace {
const double kA = 1.5874010519681994;

AtomSet fcc(int n, double rc) {
  AtomSet s;
  s.units = "lj";
  s.box.len = {n * kA, n * kA, n * kA};
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis) {
          s.mean.insert(s.mean.end(), {(i + b[0]) * kA, (j + b[1]) * kA, (k + b[2]) * kA});
          s.mass.push_back(1.0);
          s.species.push_back(1);
        }
  s.covariance.assign(3 * s.mean.size(), 0.0);
  s.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=" + std::to_string(rc) + "\n";
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::size_t bond_bytes(const Body& b) {
  return b.partner.capacity() * sizeof(std::int32_t) + b.zeta.capacity() * sizeof(double) +
         b.f0.capacity() * sizeof(double) + b.C.capacity() * sizeof(double) +
         b.family_of_bond.capacity() * sizeof(std::int64_t) + b.offsets.capacity() * sizeof(std::int64_t);
}
}  // namespace

static void ConstructionScalesWithAtomsTimesPartners() {
  std::printf(
      "bench,sizes,sizeof(FamilyBond)=%zu,bond_arrays_per_bond=%zu\n", sizeof(FamilyBond),
      sizeof(std::int32_t) + 3 * sizeof(double) + 3 * sizeof(double) + 9 * sizeof(double) + sizeof(std::int64_t));
  for (double rc : {1.7, 2.5}) {
    for (int n : {4, 6, 8, 10, 12}) {
      const AtomSet a = fcc(n, rc);
      const auto t0 = std::chrono::steady_clock::now();
      const Body b = build_body(a);
      const double t = seconds_since(t0);
      const double bonds = static_cast<double>(b.nbonds());
      std::printf(
          "bench,build,T=0,rc=%.1f,atoms=%zu,partners=%.1f,bonds=%zu,seconds=%.4f,ns_per_bond=%.1f,"
          "bytes_per_bond_bonds=%.1f,bytes_per_bond_family=%.1f\n",
          rc, a.natoms(), bonds / static_cast<double>(a.natoms()), b.nbonds(), t, 1e9 * t / bonds,
          static_cast<double>(bond_bytes(b)) / bonds,
          static_cast<double>(b.family.capacity() * sizeof(FamilyBond)) / bonds);
    }
  }
  // Thermal bodies: Gauss-Hermite quadrature (5^3 points per bond).
  for (int n : {4, 6, 8}) {
    AtomSet a = fcc(n, 2.5);
    for (std::size_t k = 0; k < a.natoms(); ++k)
      for (int c = 0; c < 3; ++c) a.covariance[9 * k + 4 * c] = 1e-3;
    const auto t0 = std::chrono::steady_clock::now();
    const Body b = build_body(a);
    const double t = seconds_since(t0);
    std::printf("bench,build,T>0,rc=2.5,atoms=%zu,partners=%.1f,bonds=%zu,seconds=%.4f,ns_per_bond=%.1f\n", a.natoms(),
                static_cast<double>(b.nbonds()) / static_cast<double>(a.natoms()), b.nbonds(), t,
                1e9 * t / static_cast<double>(b.nbonds()));
  }
}

static void FftConvolution256() {
  for (int n : {64, 128, 256}) {
    const std::array<int, 3> shape{n, n, n};
    body::Grid g;
    g.n = shape;
    g.h = {0.1, 0.1, 0.1};
    const std::size_t N = g.size();
    homogenize::Weighting phi("cubic_spline", {0.8, 0.8, 0.8}, 3);
    auto t0 = std::chrono::steady_clock::now();
    const auto kern = homogenize::kernel_on_grid(phi, g);
    const double tk = seconds_since(t0);
    std::vector<double> f(N);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> u(0, 1);
    for (auto& v : f) v = u(rng);
    double s0 = 0;
    for (double v : f) s0 += v;
    t0 = std::chrono::steady_clock::now();
    homogenize::convolve_periodic(f, shape, kern);
    const double tc = seconds_since(t0);
    double s1 = 0;
    for (double v : f) s1 += v;
    std::printf(
        "bench,fft,grid=%d^3,points=%zu,kernel_seconds=%.3f,convolution_seconds=%.3f,relative_sum_change=%.2e\n", n, N,
        tk, tc, std::abs(s1 - s0) / s0);
  }
}

static void HomogenizeFftVsDirect() {
  const Body atoms = build_body(fcc(8, 2.0));
  for (const char* method : {"fft", "direct"}) {
    homogenize::Weighting phi("cosine", {kA / 2, kA / 2, kA / 2}, 3);
    homogenize::HomogenizeOptions opt;
    opt.spacing = {kA / 4, kA / 4, kA / 4};
    opt.method = method;
    homogenize::HomogenizeReport rep;
    const auto t0 = std::chrono::steady_clock::now();
    const Body h = homogenize::homogenize_body(atoms, phi, opt, &rep);
    std::printf("bench,homogenize,method=%s,atoms=%zu,grid=%d^3,classes=%zu,nodes=%zu,bonds=%zu,seconds=%.3f\n", method,
                atoms.nodes(), rep.grid.n[0], rep.classes, h.nodes(), h.nbonds(), seconds_since(t0));
  }
}

// Characterization (not a pass/fail test): a cg-md trajectory (path in $CG_BENCH_TRAJ), per-atom
// Gaussian statistics over its frames (drift removed), the body's expected energy for
// independent Gaussian atoms vs the MD mean potential energy. They differ because thermal
// motion of neighbours is correlated (the product form ignores it); printed for the docs.
static void ThermalBodyVsMdTrajectory() {
  const char* path = std::getenv("CG_BENCH_TRAJ");
  if (!path) {
    std::printf("bench,thermal,skipped: set CG_BENCH_TRAJ to a traj.h5\n");
    return;
  }
  io::H5mdReader rd(path);
  const auto& m = rd.meta();
  const std::size_t N = m.natoms(), F = rd.frames(), first = F / 4;
  std::vector<double> s1(3 * N, 0.0), s2(9 * N, 0.0), ref;
  double pe = 0;
  const auto obs = rd.observable("potential_energy");
  for (std::size_t f = first; f < F; ++f) {
    const Frame fr = rd.frame(f);
    std::vector<double> x(3 * N);
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < N; ++k) {
      const Eigen::Vector3d p = fr.unwrapped(k);
      for (int c = 0; c < 3; ++c) x[3 * k + c] = p[c];
      com += p / static_cast<double>(N);
    }
    for (std::size_t k = 0; k < N; ++k)
      for (int c = 0; c < 3; ++c) x[3 * k + c] -= com[c];
    for (std::size_t k = 0; k < N; ++k)
      for (int r = 0; r < 3; ++r) {
        s1[3 * k + r] += x[3 * k + r];
        for (int c = 0; c < 3; ++c) s2[9 * k + 3 * r + c] += x[3 * k + r] * x[3 * k + c];
      }
    pe += obs[f];
  }
  const double n = static_cast<double>(F - first);
  AtomSet a;
  a.units = m.units;
  a.box = rd.frame(F - 1).box;
  a.mass = m.mass;
  a.species = m.species;
  a.potential = m.potential;
  a.mean.resize(3 * N);
  a.covariance.resize(9 * N);
  for (std::size_t k = 0; k < N; ++k) {
    for (int r = 0; r < 3; ++r) a.mean[3 * k + r] = s1[3 * k + r] / n;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        a.covariance[9 * k + 3 * r + c] = s2[9 * k + 3 * r + c] / n - a.mean[3 * k + r] * a.mean[3 * k + c];
  }
  double msd = 0;
  for (std::size_t k = 0; k < N; ++k)
    msd += (a.covariance[9 * k] + a.covariance[9 * k + 4] + a.covariance[9 * k + 8]) / N;
  const Body b = build_body(a);
  AtomSet a0 = a;
  std::fill(a0.covariance.begin(), a0.covariance.end(), 0.0);
  BodyOptions o0;
  o0.horizon = b.horizon;
  const Body b0 = build_body(a0, o0);
  std::printf(
      "bench,thermal_vs_md,frames=%zu,atoms=%zu,mean_square_displacement=%.4g,U_body=%.6f,U_means_T0=%.6f,"
      "MD_mean_PE=%.6f\n",
      F - first, N, msd, homogeneous_energy(b, Eigen::Matrix3d::Identity()),
      homogeneous_energy(b0, Eigen::Matrix3d::Identity()), pe / n);
}

int main(int argc, char** argv) {
  const std::pair<const char*, std::function<void()>> all[] = {
      {"ConstructionScalesWithAtomsTimesPartners", ConstructionScalesWithAtomsTimesPartners},
      {"FftConvolution256", FftConvolution256},
      {"HomogenizeFftVsDirect", HomogenizeFftVsDirect},
      {"ThermalBodyVsMdTrajectory", ThermalBodyVsMdTrajectory}};
  for (const auto& [name, run] : all) {
    bool wanted = argc == 1;
    for (int i = 1; i < argc; ++i) wanted = wanted || std::strcmp(argv[i], name) == 0;
    if (wanted) run();
  }
  return 0;
}
