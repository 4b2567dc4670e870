// The cg-density stage end to end: trajectories written with H5mdWriter, the tool run as a
// subprocess (serial and under mpirun), density.h5 read back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cg/core/units.hpp"
#include "cg/density/conformance.hpp"
#include "cg/density/density_file.hpp"
#include "cg/density/statistics.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "support/testing.hpp"
#include "unit/potential/lammps_ref.hpp"

using namespace cg;
namespace fs = std::filesystem;

namespace {
const std::string kPot = "/usr/share/lammps/potentials/";

TrajectoryMeta make_meta(std::size_t N, const std::string& units, const std::string& potential, double mass) {
  TrajectoryMeta m;
  m.units = units;
  for (std::size_t i = 0; i < N; ++i) m.id.push_back(static_cast<std::int64_t>(i + 1));
  m.species.assign(N, 1);
  m.mass.assign(N, mass);
  m.timestep = 0.005;
  m.potential = potential;
  return m;
}

void write_traj(const fs::path& p, const TrajectoryMeta& meta, const std::vector<Frame>& frames) {
  io::H5mdOptions o;
  o.thermo = false;
  o.velocities = !frames.empty() && !frames[0].v.empty();
  io::H5mdWriter w(p, meta, o);
  for (const auto& f : frames) w.append(f);
  w.finish(io::make_provenance("test", {"test"}));
}

// Wrap positions into the box and set image flags (so unwrapping is exercised).
Frame frame_from(const Box& b, const std::vector<double>& xu, std::int64_t step) {
  Frame f;
  f.step = step;
  f.time = 0.005 * static_cast<double>(step);
  f.box = b;
  const std::size_t N = xu.size() / 3;
  f.x.assign(3 * N, 0.0);
  f.image.assign(3 * N, 0);
  for (std::size_t i = 0; i < N; ++i) {
    Eigen::Vector3d s = b.to_fractional(Eigen::Vector3d(xu[3 * i], xu[3 * i + 1], xu[3 * i + 2]));
    Eigen::Vector3d n = s.array().floor();
    const Eigen::Vector3d w = b.from_fractional(s - n);
    for (int k = 0; k < 3; ++k) {
      f.x[3 * i + k] = w[k];
      f.image[3 * i + k] = static_cast<std::int32_t>(n[k]);
    }
  }
  return f;
}

// An fcc crystal of cells^3 cells (lattice constant a) in its periodic box, and `nframes` frames
// with Gaussian displacements of width sigma (seeded), wrapped with image flags.
struct NoisyCrystal {
  std::vector<double> x0;
  Box box;
  std::vector<Frame> frames;
};
NoisyCrystal noisy_fcc(int cells, double a, int nframes, double sigma, unsigned seed) {
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  NoisyCrystal c;
  for (int i = 0; i < cells; ++i)
    for (int j = 0; j < cells; ++j)
      for (int k = 0; k < cells; ++k)
        for (auto& bb : basis) c.x0.insert(c.x0.end(), {(i + bb[0]) * a, (j + bb[1]) * a, (k + bb[2]) * a});
  c.box.len = {cells * a, cells * a, cells * a};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, sigma);
  for (int fi = 0; fi < nframes; ++fi) {
    std::vector<double> x = c.x0;
    for (double& v : x) v += g(rng);
    c.frames.push_back(frame_from(c.box, x, fi));
  }
  return c;
}

std::string tool_cmd() { return cg::testing::tool("cg-density").string() + " -q "; }

// The options of the density histogram of a cubic box of edge L on an n^3 grid: a cell kernel
// whose half widths are half the grid spacing (one grid point per atom), written in full precision.
std::string histogram_opts(double L, int n) {
  const double hw = L / n / 2;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                " --set kernel.type=cell --set kernel.half_widths=[%.17g,%.17g,%.17g] --set grid.shape=[%d,%d,%d] ", hw,
                hw, hw, n, n, n);
  return buf;
}
// This process may have initialised MPI itself (embedded LAMMPS in another test); its singleton
// variables must not leak into mpirun.
const std::string clean =
    "unset $(env | sed -n "
    "'s/"
    "^\\(PMIX_[^=]*\\|OMPI_COMM_[^=]*\\|OMPI_MCA_ess[^=]*\\|OMPI_MCA_orte[^=]*\\|OMPI_MCA_pmix[^=]*\\|OMPI_FIRST_"
    "RANKS\\|OMPI_APP_CTX[^=]*\\|OMPI_MCA_initial_wdir\\|OMPI_UNIVERSE_SIZE\\|OMPI_NUM_APP_CTX\\|OMPI_FILE_LOCATION\\|"
    "OMPI_MCA_mpi_oversubscribe\\|OMPI_MCA_shmem_RUNTIME_QUERY_hint\\)=.*/\\1/p'); ";
}  // namespace

TEST(density_stage, StrainedEamCrystalStressAndMassThroughTheTool) {
  // T = 0 strained triclinic Cu (EAM), 2 identical frames; the cell kernel spanning the box at one
  // point and the grid's box average both equal LAMMPS' virial stress (1e-8 relative).
  std::vector<std::string> c = {"units metal",
                                "atom_style atomic",
                                "boundary p p p",
                                "lattice fcc 3.615",
                                "region box prism 0 3 0 3 0 3 0 0 0 units lattice",
                                "create_box 1 box",
                                "create_atoms 1 box",
                                "mass 1 63.55",
                                "pair_style eam",
                                "pair_coeff * * " + kPot + "Cu_u3.eam",
                                "change_box all x scale 1.01 y scale 0.99 xy final 0.2 remap units lattice"};
  const auto ref = cg::testing::run_lammps(c);
  cg::testing::TempDir d;
  const std::string pot = "style = \"eam\"\nfile = \"" + kPot + "Cu_u3.eam\"\n";
  auto meta = make_meta(ref.natoms(), "metal", pot, 63.55);
  std::vector<double> xu = ref.x;
  for (std::size_t i = 0; i < xu.size(); i += 3) xu[i] += 2 * ref.box.len[0];  // far images: flags = 2
  write_traj(d / "t.h5", meta, {frame_from(ref.box, xu, 0), frame_from(ref.box, xu, 10)});
  const auto r = cg::testing::run(
      tool_cmd() + (d / "t.h5").string() + " --set kernel.type=quartic_sphere --set kernel.radius=4.0" +
      " --set grid.shape=[8,8,8] --set fields.per_frame=true -o " + (d / "dens.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  auto f = h5::File::open_read(d / "dens.h5");
  const auto& root = f.root();
  EXPECT_EQ(root.attr_int("schema_version"), 1);
  std::vector<hsize_t> dims;
  const auto sig = root.read<double>("fields/stress_potential", &dims);
  ASSERT_EQ(dims.size(), 4u);
  EXPECT_EQ(root.attr_string("unit", "fields/stress_potential"), cg::units("metal").unit(Dim::pressure));
  const double ps = std::max({std::abs(ref.p[0]), std::abs(ref.p[1]), std::abs(ref.p[2])});
  for (int k = 0; k < 6; ++k) {
    double avg = 0;
    for (std::size_t g = 0; g < 512; ++g) avg += sig[6 * g + k];
    EXPECT_NEAR(avg / 512, -ref.p[k], 1e-8 * ps) << k;
  }
  const auto rho = root.read<double>("fields/mass_density");
  double M = 0;
  for (double v : rho) M += v;
  EXPECT_NEAR(M * ref.box.volume() / 512, 63.55 * static_cast<double>(ref.natoms()), 1e-12 * 63.55 * ref.natoms());
  const auto mean = root.read<double>("atoms/mean_position");
  for (std::size_t i = 0; i < mean.size(); ++i) EXPECT_NEAR(mean[i], xu[i], 1e-9);
  const auto cov = root.read<double>("atoms/covariance");
  for (double v : cov) EXPECT_NEAR(v, 0.0, 1e-12);
  EXPECT_EQ(root.read_string("parameters/potential"), pot);
  // What cg-body reads back.
  const auto atoms = density::read_density_atoms(d / "dens.h5");
  EXPECT_EQ(atoms.natoms(), ref.natoms());
  EXPECT_EQ(atoms.units, "metal");
  EXPECT_EQ(atoms.potential, pot);
  EXPECT_NEAR(atoms.box.xy, ref.box.xy, 1e-12);
  EXPECT_NEAR(atoms.mean_of(3)[0], xu[9], 1e-9);
  EXPECT_NEAR(atoms.covariance_of(3).norm(), 0.0, 1e-12);
  std::vector<hsize_t> pd;
  root.read<double>("frames/fields/stress", &pd);
  EXPECT_EQ(pd[0], 2u);
  EXPECT_TRUE(root.exists("provenance"));
  // Cell kernel spanning the box, one point.
  const auto r2 =
      cg::testing::run(tool_cmd() + (d / "t.h5").string() +
                       " --set kernel.type=cell --set grid.points=[1.0,2.0,3.0] -o " + (d / "cell.h5").string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  auto f2 = h5::File::open_read(d / "cell.h5");
  const auto s2 = f2.root().read<double>("fields/stress_potential");
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(s2[k], -ref.p[k], 1e-8 * ps) << k;
}

TEST(density_stage, MpiRanksGiveTheSameFile) {
  // Thermal LJ frames (seeded): 1 rank vs 2 ranks must agree to the last bit in every field.
  const int n = 3;
  std::vector<double> x0;
  const double a = 1.5874;  // fcc at rho = 1/a^3*4
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (auto& bb : basis) x0.insert(x0.end(), {(i + bb[0]) * a, (j + bb[1]) * a, (k + bb[2]) * a});
  Box b;
  b.len = {n * a, n * a, n * a};
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 0.05), gv(0, 0.3);
  std::vector<Frame> frames;
  for (int fi = 0; fi < 5; ++fi) {
    std::vector<double> x = x0;
    for (double& v : x) v += g(rng);
    Frame f = frame_from(b, x, fi);
    f.v.resize(x.size());
    for (double& v : f.v) v = gv(rng);
    frames.push_back(f);
  }
  cg::testing::TempDir d;
  write_traj(d / "t.h5",
             make_meta(x0.size() / 3, "lj", "style = \"lj/cut\"\nepsilon = 1.0\nsigma = 1.0\ncutoff = 2.5\n", 1.0),
             frames);
  const std::string opts = " --set kernel.radius=2.0 --set grid.shape=[6,6,6] --set fields.per_frame=true ";
  auto r1 = cg::testing::run(tool_cmd() + (d / "t.h5").string() + opts + "-o " + (d / "s.h5").string());
  ASSERT_EQ(r1.status, 0) << r1.err;
  auto r2 = cg::testing::run(clean + "mpirun -np 2 --oversubscribe " + tool_cmd() + (d / "t.h5").string() + opts +
                             "-o " + (d / "m.h5").string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  // An output failure on rank 0 ends every rank with one clear line (no hang).
  auto bad = cg::testing::run(clean + "timeout 60 mpirun -np 2 --oversubscribe " + tool_cmd() + (d / "t.h5").string() +
                              opts + "-o " + (d / "missing" / "m.h5").string());
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.status, 124) << "timed out";
  EXPECT_NE(bad.err.find("does not exist"), std::string::npos) << bad.err;
  auto fs1 = h5::File::open_read(d / "s.h5"), fs2 = h5::File::open_read(d / "m.h5");
  for (const char* name : {"fields/mass_density", "fields/stress", "fields/temperature", "fields/velocity",
                           "frames/fields/stress_kinetic", "atoms/mean_position", "atoms/covariance"}) {
    const auto A = fs1.root().read<double>(name), B = fs2.root().read<double>(name);
    ASSERT_EQ(A.size(), B.size()) << name;
    for (std::size_t i = 0; i < A.size(); ++i) ASSERT_EQ(A[i], B[i]) << name << " " << i;
  }
}

TEST(density_stage, DensityOnlyFramesSummedDirectlyEqualThePerFramePath) {
  // Mass and number density only: every frame is stamped into one accumulator (no per-frame
  // derivation); with fields.per_frame the frames go through the per-frame path; under mpirun
  // the ranks' sums are added. All equal to round-off; the statistics are bitwise equal.
  const auto [x0, b, frames] = noisy_fcc(3, 1.5874, 6, 0.08, 8);
  cg::testing::TempDir d;
  write_traj(d / "t.h5", make_meta(x0.size() / 3, "lj", "", 1.5), frames);
  const std::string opts = " --set kernel.radius=1.5 --set grid.shape=[9,9,9] --set fields.stress=false ";
  const auto r1 = cg::testing::run(tool_cmd() + (d / "t.h5").string() + opts + "-o " + (d / "s.h5").string());
  ASSERT_EQ(r1.status, 0) << r1.err;
  const auto r2 = cg::testing::run(tool_cmd() + (d / "t.h5").string() + opts + "--set fields.per_frame=true -o " +
                                   (d / "p.h5").string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  const auto r3 = cg::testing::run(clean + "mpirun -np 2 --oversubscribe " + tool_cmd() + (d / "t.h5").string() + opts +
                                   "-o " + (d / "m.h5").string());
  ASSERT_EQ(r3.status, 0) << r3.err;
  auto fs1 = h5::File::open_read(d / "s.h5");
  for (const char* other : {"p.h5", "m.h5"}) {
    auto fs2 = h5::File::open_read(d / other);
    for (const char* name : {"fields/mass_density", "fields/number_density"}) {
      const auto A = fs1.root().read<double>(name), B = fs2.root().read<double>(name);
      ASSERT_EQ(A.size(), B.size()) << name;
      double scale = 0;
      for (double v : A) scale = std::max(scale, std::abs(v));
      ASSERT_GT(scale, 0);
      for (std::size_t i = 0; i < A.size(); ++i)
        ASSERT_NEAR(A[i], B[i], 1e-13 * scale) << other << " " << name << " " << i;
    }
    for (const char* name : {"atoms/mean_position", "atoms/covariance"}) {
      const auto A = fs1.root().read<double>(name), B = fs2.root().read<double>(name);
      ASSERT_EQ(A, B) << other << " " << name;
    }
    EXPECT_FALSE(fs2.root().exists("fields/velocity")) << other;
  }
}

TEST(density_stage, FieldsOnlyWithoutPerAtomStatistics) {
  // statistics.per_atom = false: the fields are stamped from the stored (wrapped) positions
  // instead of the unwrapped ones -- the same periodic images, so the same fields to round-off
  // (here bitwise: a histogram, whose bins do not depend on the image) -- and /atoms keeps only
  // id, species and mass. cg-body refuses such a file with one line; kde and conformance need
  // the statistics and are refused.
  const double a = 1.5874;
  const auto [x0, b, frames] = noisy_fcc(3, a, 4, 0.3, 9);  // sigma 0.3: atoms cross the box faces (image flags)
  cg::testing::TempDir d;
  write_traj(d / "t.h5", make_meta(x0.size() / 3, "lj", "", 1.5), frames);
  const std::string opts = histogram_opts(3 * a, 9) + "--set fields.stress=false ";
  const auto r1 = cg::testing::run(tool_cmd() + (d / "t.h5").string() + opts + "-o " + (d / "s.h5").string());
  ASSERT_EQ(r1.status, 0) << r1.err;
  const auto r2 = cg::testing::run(tool_cmd() + (d / "t.h5").string() + opts + "--set statistics.per_atom=false -o " +
                                   (d / "f.h5").string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  auto A = h5::File::open_read(d / "s.h5"), B = h5::File::open_read(d / "f.h5");
  for (const char* name : {"fields/mass_density", "fields/number_density"})
    EXPECT_EQ(A.root().read<double>(name), B.root().read<double>(name)) << name;
  EXPECT_TRUE(A.root().exists("atoms/mean_position"));
  EXPECT_FALSE(B.root().exists("atoms/mean_position"));
  EXPECT_FALSE(B.root().exists("atoms/covariance"));
  EXPECT_EQ(B.root().read<double>("atoms/mass"), A.root().read<double>("atoms/mass"));
  EXPECT_EQ(B.root().open("atoms").attr_string("statistics"), "none");
  const auto body = cg::testing::run(cg::testing::tool("cg-body").string() + " " + (d / "f.h5").string() + " -o " +
                                     (d / "b.h5").string());
  EXPECT_NE(body.status, 0);
  EXPECT_NE(body.err.find("per_atom = false"), std::string::npos) << body.err;
  EXPECT_EQ(cg::testing::count_lines(body.err), 1) << body.err;
  EXPECT_FALSE(fs::exists(d / "b.h5"));
  const auto kde = cg::testing::run(
      tool_cmd() + (d / "t.h5").string() + opts +
      "--set statistics.per_atom=false --set statistics.kde_points=4 --set statistics.kde_half_width=0.5 -o " +
      (d / "k.h5").string());
  EXPECT_EQ(kde.status, 2) << kde.err;
  EXPECT_NE(kde.err.find("statistics.kde_points"), std::string::npos) << kde.err;
  EXPECT_FALSE(fs::exists(d / "k.h5"));
}

TEST(density_stage, HistogramReadAheadEqualsOneThreadAndStopsAtABadFrame) {
  // A one-thread histogram on 2 threads reads frame q + 1 on a helper thread while frame q is
  // stamped. Its file must equal the 1-thread run's (which reads in line) bit for bit, hold the
  // total mass (sum of the bins x cell volume), and a bad frame in the middle must still stop the
  // run with one line naming it and no output.
  const double a = 1.5874;
  const auto [x0, b, frames] = noisy_fcc(3, a, 7, 0.2, 21);
  cg::testing::TempDir d;
  write_traj(d / "t.h5", make_meta(x0.size() / 3, "lj", "", 1.5), frames);
  const std::string opts = histogram_opts(3 * a, 9) + "--set fields.stress=false --set statistics.per_atom=false ";
  const auto r2 = cg::testing::run("OMP_NUM_THREADS=2 " + tool_cmd() + (d / "t.h5").string() + opts + "-o " +
                                   (d / "two.h5").string());
  ASSERT_EQ(r2.status, 0) << r2.err;
  const auto r1 = cg::testing::run("OMP_NUM_THREADS=1 " + tool_cmd() + (d / "t.h5").string() + opts + "-o " +
                                   (d / "one.h5").string());
  ASSERT_EQ(r1.status, 0) << r1.err;
  auto A = h5::File::open_read(d / "two.h5"), B = h5::File::open_read(d / "one.h5");
  for (const char* name : {"fields/mass_density", "fields/number_density", "grid/points"})
    EXPECT_EQ(A.root().read<double>(name), B.root().read<double>(name)) << name;
  double mass = 0;
  for (double v : A.root().read<double>("fields/mass_density")) mass += v;
  const double cell = std::pow(3 * a / 9, 3);
  EXPECT_NEAR(mass * cell, 1.5 * static_cast<double>(x0.size() / 3), 1e-12 * 1.5 * static_cast<double>(x0.size()));

  // Frame 4 of 7 gets a NaN coordinate.
  {
    const hid_t f = H5Fopen((d / "t.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t ds = H5Dopen2(f, "particles/all/position/value", H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    const hsize_t at[3] = {4, 5, 1}, one[3] = {1, 1, 1};
    H5Sselect_hyperslab(space, H5S_SELECT_SET, at, nullptr, one, nullptr);
    const hid_t mem = H5Screate_simple(3, one, nullptr);
    const double nan = std::nan("");
    ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &nan), 0);
    H5Sclose(mem), H5Sclose(space), H5Dclose(ds), H5Fclose(f);
  }
  const auto bad = cg::testing::run("OMP_NUM_THREADS=2 " + tool_cmd() + (d / "t.h5").string() + opts + "-o " +
                                    (d / "bad.h5").string());
  EXPECT_EQ(bad.status, 1) << bad.err;
  EXPECT_NE(bad.err.find("frame 4"), std::string::npos) << bad.err;
  EXPECT_EQ(cg::testing::count_lines(bad.err), 1) << bad.err;
  EXPECT_FALSE(fs::exists(d / "bad.h5"));
}

TEST(density_stage, BadInputsFailWithOneLineAndNoOutput) {
  cg::testing::TempDir d;
  Box b;
  b.len = {10, 10, 10};
  std::vector<double> x = {1, 1, 1, 5, 5, 5, 8, 2, 3, 2, 7, 7};
  write_traj(d / "t.h5", make_meta(4, "lj", "", 1.0), {frame_from(b, x, 0)});
  write_traj(d / "empty.h5", make_meta(4, "lj", "", 1.0), {});
  std::vector<double> x3 = {1, 1, 1, 5, 5, 5, 8, 2, 3};
  write_traj(d / "three.h5", make_meta(3, "lj", "", 1.0), {frame_from(b, x3, 0)});
  struct Case {
    std::string args;
    int status;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {(d / "t.h5").string() + " --set kernel.radius=5.5", 2, "half the periodic box"},
      {(d / "empty.h5").string() + " --set kernel.radius=2", 1, "no frames"},
      {(d / "t.h5").string() + " --set kernel.radius=2 --reference " + (d / "three.h5").string(), 2,
       "different atom set"},
      {(d / "t.h5").string() + " --set kernel.radius=2 --set kernel.colour=1", 2, "colour"},
      {(d / "t.h5").string() + " --set kernel.type=sinc --set kernel.radius=2", 2, "unknown kernel"},
  };
  for (const auto& c : cases) {
    const auto r = cg::testing::run(tool_cmd() + c.args + " -o " + (d / "out.h5").string());
    EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << r.err;
    EXPECT_EQ(cg::testing::count_lines(r.err), 1) << r.err;
    EXPECT_FALSE(fs::exists(d / "out.h5"));
  }
  for (const auto& name : cg::testing::list_dir(d.path())) EXPECT_EQ(name.find("out.h5"), std::string::npos) << name;
  // Registries.
  const auto lk = cg::testing::run(tool_cmd() + "--list-kernels --list-potentials");
  EXPECT_EQ(lk.status, 0);
  for (const char* w : {"quartic_sphere", "cell", "gaussian", "eam/fs", "lj/cut", "harmonic"})
    EXPECT_NE(lk.out.find(w), std::string::npos) << w;
}

TEST(density_statistics, MeanCovarianceAndDriftWithImageFlags) {
  // 50 atoms, 4000 frames, anisotropic Gaussian noise (seeded) around sites near the box edge,
  // plus a uniform drift that must be removed. Mean within 5 standard errors, covariance within
  // 5 sigma of its sampling error (var of a variance ~ 2 s^4 / n).
  const std::size_t N = 50, F = 4000;
  Box b;
  b.len = {5, 6, 7};
  b.xy = 0.5;
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> site(3 * N);
  for (auto& s : site) s = 5 * u(rng) - 0.1;
  const Eigen::Matrix3d L = (Eigen::Matrix3d() << 0.2, 0, 0, 0.05, 0.1, 0, 0.02, 0.03, 0.15).finished();
  const Eigen::Matrix3d Sigma = L * L.transpose();
  std::normal_distribution<double> g(0, 1);
  density::AtomStatistics st(std::vector<double>(N, 2.0), F, 5, true);
  std::vector<double> noise_mean(3 * N, 0.0);
  for (std::size_t f = 0; f < F; ++f) {
    std::vector<double> x(3 * N);
    const Eigen::Vector3d drift(0.001 * f, -0.0005 * f, 0.002 * f);
    Eigen::Vector3d mean_noise = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> z(N);
    for (std::size_t i = 0; i < N; ++i) {
      z[i] = L * Eigen::Vector3d(g(rng), g(rng), g(rng));
      mean_noise += z[i] / N;
    }
    for (std::size_t i = 0; i < N; ++i)
      for (int k = 0; k < 3; ++k) {
        // the COM fluctuation of the noise itself is removed too: subtract it to know the truth
        x[3 * i + k] = site[3 * i + k] + z[i][k] + drift[k];
        noise_mean[3 * i + k] += (z[i][k] - mean_noise[k]) / F;
      }
    if (f == 0) {
      // first-frame COM is the reference: the expected mean is site + <z - zbar> + zbar_0
      for (std::size_t i = 0; i < N; ++i)
        for (int k = 0; k < 3; ++k) site[3 * i + k] += mean_noise[k];
    }
    st.add(frame_from(b, x, static_cast<std::int64_t>(f)));
  }
  const auto mean = st.mean(), cov = st.covariance(), se = st.stderr_mean();
  const double sig = std::sqrt(Sigma.diagonal().maxCoeff() / F);
  for (std::size_t i = 0; i < 3 * N; ++i) {
    EXPECT_NEAR(mean[i], site[i] + noise_mean[i], 1e-9);  // exact bookkeeping of drift removal
    EXPECT_NEAR(mean[i], site[i], 5 * sig);
    // 5-block standard error: chi distribution with 4 dof, [0.1, 3] x sigma holds with p > 0.9999.
    const double sk = std::sqrt(Sigma(i % 3, i % 3) * (1.0 - 1.0 / N) / F);
    EXPECT_GT(se[i], 0.1 * sk);
    EXPECT_LT(se[i], 3 * sk);
  }
  const double shrink = 1.0 - 1.0 / N;  // COM removal takes out 1/N of each atom's variance
  for (std::size_t i = 0; i < N; ++i)
    for (int k = 0; k < 3; ++k)
      for (int l = 0; l < 3; ++l) {
        const double s = Sigma(k, l) * shrink,
                     e = std::sqrt((Sigma(k, k) * Sigma(l, l) + Sigma(k, l) * Sigma(k, l)) / F);
        EXPECT_NEAR(cov[9 * i + 3 * k + l], s, 5 * e) << i << " " << k << l;
      }
}

TEST(density_conformance, GaussianMapAndDeformationGradientRecoverAffineMaps) {
  // Symmetric positive definite F: the per-atom OT map equals F (1e-10); the kernel least-squares
  // field equals any affine F, rotation included (1e-10), also across periodic images.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  for (int t = 0; t < 10; ++t) {
    Eigen::Matrix3d B;
    for (int i = 0; i < 9; ++i) B(i / 3, i % 3) = g(rng);
    const Eigen::Matrix3d SP = B * B.transpose() + 0.5 * Eigen::Matrix3d::Identity();
    Eigen::Matrix3d Q;
    for (int i = 0; i < 9; ++i) Q(i / 3, i % 3) = 0.1 * g(rng);
    const Eigen::Matrix3d F = Eigen::Matrix3d::Identity() + 0.5 * (Q + Q.transpose());
    const Eigen::Matrix3d A = density::gaussian_transport(SP, F * SP * F.transpose());
    EXPECT_LT((A - F).norm(), 1e-10 * F.norm());
  }
  // Deformation gradient field from means.
  Box rb;
  rb.len = {8, 8, 8};
  rb.periodic = {false, false, false};  // a general F does not keep the LAMMPS triangular box form
  std::uniform_real_distribution<double> u(0, 8);
  std::vector<double> X, y;
  Eigen::Matrix3d F;
  F << 1.02, 0.05, 0.0, -0.03, 0.98, 0.01, 0.02, 0.0, 1.01;
  for (int i = 0; i < 400; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng)), q = F * p + Eigen::Vector3d(0.3, -0.2, 0.1);
    X.insert(X.end(), {p[0], p[1], p[2]});
    y.insert(y.end(), {q[0], q[1], q[2]});
  }
  Box db = rb;
  density::Sampling s;
  s.shape = {3, 3, 3};
  const auto Ff =
      density::deformation_gradient_field(density::Kernel(density::KernelType::quartic_sphere, 3.5), s, rb, db, X, y);
  for (std::size_t p = 0; p < s.size(); ++p)
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(Ff[9 * p + k], F(k / 3, k % 3), 1e-10) << p;
  // 1D monotone rearrangement: exact on a monotone map of the samples.
  std::vector<double> r1, d1;
  for (int i = 0; i < 200; ++i) {
    const double v = g(rng);
    r1.push_back(v);
    d1.push_back(std::exp(v) + 2 * v);
  }
  density::MonotoneMap1D m(r1, d1);
  for (double v : r1) EXPECT_NEAR(m(v), std::exp(v) + 2 * v, 1e-12);
  density::MonotoneMap1D lin({0, 1, 2, 3}, {1, 3, 5, 7});
  EXPECT_NEAR(lin(1.5), 4.0, 1e-14);
}

TEST(density_stage, ConformanceThroughTheTool) {
  // Reference: thermal frames; deformed: the same frames mapped by a symmetric F (box too).
  Box rb;
  rb.len = {9, 9, 9};
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0, 9);
  std::normal_distribution<double> g(0, 0.1);
  const std::size_t N = 300;
  std::vector<double> site;
  for (std::size_t i = 0; i < 3 * N; ++i) site.push_back(u(rng));
  Eigen::Matrix3d F;
  F << 1.03, 0.01, 0.0, 0.01, 0.97, 0.0, 0.0, 0.0,
      1.0;  // keeps the LAMMPS upper-triangular box form? no: use h' = F h below
  std::vector<Frame> fr, fd;
  const Eigen::Matrix3d hd = F * rb.h();
  // LAMMPS boxes are upper triangular: rotate F h into that form by QR (F = R_rot * U); use U.
  Eigen::HouseholderQR<Eigen::Matrix3d> qr(hd);
  Eigen::Matrix3d Rm = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d Qm = qr.householderQ();
  for (int k = 0; k < 3; ++k)
    if (Rm(k, k) < 0) {
      Rm.row(k) *= -1;
      Qm.col(k) *= -1;
    }
  const Eigen::Matrix3d Fu = Qm.transpose() * F;  // the map that takes h to the triangular Rm
  const Box db = Box::from_h(Rm);
  for (int f = 0; f < 20; ++f) {
    std::vector<double> x = site, y(3 * N);
    for (double& v : x) v += g(rng);
    for (std::size_t i = 0; i < N; ++i) {
      const Eigen::Vector3d q = Fu * Eigen::Vector3d(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
      y[3 * i] = q[0], y[3 * i + 1] = q[1], y[3 * i + 2] = q[2];
    }
    fr.push_back(frame_from(rb, x, f));
    fd.push_back(frame_from(db, y, f));
  }
  cg::testing::TempDir d;
  write_traj(d / "ref.h5", make_meta(N, "lj", "", 1.0), fr);
  write_traj(d / "def.h5", make_meta(N, "lj", "", 1.0), fd);
  const auto r =
      cg::testing::run(tool_cmd() + (d / "def.h5").string() + " --reference " + (d / "ref.h5").string() +
                       " --set kernel.radius=3.0 --set grid.shape=[3,3,3] --set statistics.remove_drift=false -o " +
                       (d / "c.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  auto f = h5::File::open_read(d / "c.h5");
  const auto Fg = f.root().read<double>("conformance/deformation_gradient");
  for (std::size_t p = 0; p < 27; ++p)
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(Fg[9 * p + k], Fu(k / 3, k % 3), 1e-9);
  // The Gaussian OT map is characterized without its formula: the unique symmetric positive
  // definite A with A S_P A = S_p. Every deformed frame is Fu times the reference frame, so the
  // deformed covariance is S_p = Fu S_P Fu^T exactly (Fu is not symmetric: A is not Fu). Each
  // atom's A from the tool must be symmetric, positive definite and push S_P (the reference
  // covariance the tool stored) onto Fu S_P Fu^T to 1e-8 relative (round-off of the sample
  // covariances and square roots; a map that were Fu, its symmetric part, or a square root off by
  // 1e-4 would fail).
  const auto A = f.root().read<double>("conformance/gaussian_map");
  const auto SP = f.root().read<double>("conformance/reference_covariance");
  ASSERT_EQ(A.size(), 9 * N);
  ASSERT_EQ(SP.size(), 9 * N);
  double worst = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> Ai(&A[9 * i]), Si(&SP[9 * i]);
    const Eigen::Matrix3d target = Fu * Si * Fu.transpose();
    EXPECT_LT((Ai - Ai.transpose()).norm(), 1e-10 * Ai.norm()) << "atom " << i << ": not symmetric";
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Ai).eigenvalues().minCoeff(), 0.0) << "atom " << i;
    worst = std::max(worst, (Ai * Si * Ai - target).norm() / target.norm());
  }
  EXPECT_LT(worst, 1e-8) << "largest relative error of A S_P A = Fu S_P Fu^T";
  EXPECT_GT((Fu - Fu.transpose()).norm(), 1e-3) << "the test needs a non-symmetric map";
}

TEST(density_stage, CgMdEamTrajectoryCellStressEqualsLammpsPressureTensor) {
  // End to end at T = 300 K: cg-md (LAMMPS, EAM/alloy Cu) -> cg-density with the cell kernel
  // spanning the box. Per frame the Hardy stress (potential + kinetic about the box's mean
  // velocity) equals minus LAMMPS' pressure tensor; the kinetic parts differ only by the
  // centre-of-mass term, M |v_cm|^2/V, which the Langevin run keeps below 1e-6 of the pressure.
  cg::testing::TempDir d;
  d.write("md.toml", R"(units = "metal"
masses = [63.55]
[lattice]
style = "fcc"
constant = 3.615
replicate = [3, 3, 3]
[potential]
style = "eam/alloy"
file = "Cu_mishin1.eam.alloy"
elements = ["Cu"]
[run]
temperature = 300.0
ensemble = "langevin"
timestep = 0.002
damping = 0.1
equilibration_steps = 200
production_steps = 200
sample_every = 50
seed = 1234
)");
  const auto md = cg::testing::run(cg::testing::tool("cg-md").string() + " -q -c " + (d / "md.toml").string() + " -o " +
                                   (d / "traj.h5").string());
  ASSERT_EQ(md.status, 0) << md.err;
  const auto r =
      cg::testing::run(tool_cmd() + (d / "traj.h5").string() +
                       " --set kernel.type=cell --set grid.points=[1.0,1.0,1.0] --set fields.per_frame=true -o " +
                       (d / "c.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  auto t = h5::File::open_read(d / "traj.h5");
  auto c = h5::File::open_read(d / "c.h5");
  const auto P = t.root().read<double>("observables/pressure_tensor/value");  // [F,3,3]
  const auto S = c.root().read<double>("frames/fields/stress");               // [F,1,6]
  const std::size_t F = S.size() / 6;
  ASSERT_EQ(P.size(), 9 * F);
  const int ij[6] = {0, 4, 8, 1, 2, 5};
  for (std::size_t f = 0; f < F; ++f) {
    const double scale = std::abs(P[9 * f]) + std::abs(P[9 * f + 4]) + std::abs(P[9 * f + 8]);
    for (int k = 0; k < 6; ++k)
      EXPECT_NEAR(S[6 * f + k], -P[9 * f + ij[k]], 1e-6 * scale) << "frame " << f << " comp " << k;
  }
}

TEST(density_statistics, KernelDensityEstimateIsNormalizedAndCentred) {
  // 3 atoms, 3000 isotropic Gaussian samples (sd 0.1) each; local grid 21^3, half width 0.6 about
  // the mean, bandwidth 0.15: sum P dV = 1 to 1e-6 (the grid covers 4.5 sd + bandwidth); the KDE mean
  // matches the sample mean within a grid spacing / 10; per-axis variance = s^2 + b^2/9 (the
  // quartic sphere's) within 10%.
  const std::size_t N = 3, F = 3000;
  Box b;
  b.len = {10, 10, 10};
  std::mt19937_64 rng(17);
  std::normal_distribution<double> g(0, 0.1);
  density::AtomStatistics st(std::vector<double>(N, 1.0), F, 5, false);
  st.enable_kde(21, 0.6, 0.15);
  const std::vector<double> site = {2, 3, 4, 5, 5, 5, 9.95, 0.02, 7};
  std::vector<Frame> frames;
  for (std::size_t f = 0; f < F; ++f) {
    std::vector<double> x(3 * N);
    for (std::size_t i = 0; i < 3 * N; ++i) x[i] = site[i] + g(rng);
    frames.push_back(frame_from(b, x, static_cast<std::int64_t>(f)));
    st.add(frames.back());
  }
  for (const auto& fr : frames) st.add_kde(fr);
  const auto k = st.kde(), o = st.kde_origin(), mean = st.mean(), cov = st.covariance();
  const int n = 21;
  const double h = 1.2 / n, dV = h * h * h;
  for (std::size_t i = 0; i < N; ++i) {
    double tot = 0, m[3] = {0, 0, 0}, v[3] = {0, 0, 0};
    for (int a = 0; a < n; ++a)
      for (int bb = 0; bb < n; ++bb)
        for (int c = 0; c < n; ++c) {
          const double p = k[i * n * n * n + (a * n + bb) * n + c] * dV;
          const double xg[3] = {o[3 * i] + a * h, o[3 * i + 1] + bb * h, o[3 * i + 2] + c * h};
          tot += p;
          for (int q = 0; q < 3; ++q) m[q] += p * xg[q], v[q] += p * xg[q] * xg[q];
        }
    EXPECT_NEAR(tot, 1.0, 1e-6);
    for (int q = 0; q < 3; ++q) {
      EXPECT_NEAR(m[q], mean[3 * i + q], h / 10) << i << " " << q;
      const double var = v[q] - m[q] * m[q], expect = cov[9 * i + 4 * q] + 0.15 * 0.15 / 9;
      EXPECT_NEAR(var, expect, 0.1 * expect) << i << " " << q;
    }
  }
}

TEST(density_stage, CgMdHarmonicChainCellStressEqualsLammpsPressure) {
  // cg-md's periodic harmonic chain (LAMMPS bond style harmonic, K = mu/2): the cell-kernel
  // Hardy stress xx per frame equals minus LAMMPS' pxx (1e-6 relative, the centre-of-mass
  // kinetic term), and the chain topology of the potential matches LAMMPS' bonds.
  cg::testing::TempDir d;
  d.write("chain.toml", R"(units = "lj"
masses = [1.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [64]
[potential]
style = "harmonic"
spring = 1.0
[run]
temperature = 0.05
ensemble = "langevin"
timestep = 0.01
damping = 1.0
equilibration_steps = 200
production_steps = 200
sample_every = 50
seed = 99
)");
  const auto md = cg::testing::run(cg::testing::tool("cg-md").string() + " -q -c " + (d / "chain.toml").string() +
                                   " -o " + (d / "chain.h5").string());
  ASSERT_EQ(md.status, 0) << md.err;
  const auto r =
      cg::testing::run(tool_cmd() + (d / "chain.h5").string() +
                       " --set kernel.type=cell --set grid.points=[1.0,0.0,0.0] --set fields.per_frame=true -o " +
                       (d / "c.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  auto t = h5::File::open_read(d / "chain.h5");
  auto c = h5::File::open_read(d / "c.h5");
  const auto P = t.root().read<double>("observables/pressure_tensor/value");
  const auto S = c.root().read<double>("frames/fields/stress");
  const std::size_t F = S.size() / 6;
  ASSERT_EQ(P.size(), 9 * F);
  double scale = 0;
  for (std::size_t f = 0; f < F; ++f) scale = std::max(scale, std::abs(P[9 * f]));
  ASSERT_GT(scale, 0);
  for (std::size_t f = 0; f < F; ++f) EXPECT_NEAR(S[6 * f], -P[9 * f], 1e-6 * scale) << "frame " << f;
}

TEST(density_stage, MonotoneMapAlongXThroughTheTool) {
  // Deformed = reference stretched along x (x -> 1.2 x + 0.3, box too): the per-atom 1D monotone
  // rearrangement is exactly that affine map, so deformed quantiles = 1.2 reference + 0.3 (1e-10).
  Box rb;
  rb.len = {20, 6, 6};
  Box db = rb;
  db.len[0] = 24;
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0, 0.1);
  const std::size_t N = 20;
  std::vector<Frame> fr, fd;
  for (int f = 0; f < 40; ++f) {
    std::vector<double> x(3 * N), y(3 * N);
    for (std::size_t i = 0; i < N; ++i) {
      x[3 * i] = 1.0 * static_cast<double>(i) + 0.5 + g(rng);
      x[3 * i + 1] = 3 + g(rng);
      x[3 * i + 2] = 3 + g(rng);
      y[3 * i] = 1.2 * x[3 * i] + 0.3;
      y[3 * i + 1] = x[3 * i + 1];
      y[3 * i + 2] = x[3 * i + 2];
    }
    fr.push_back(frame_from(rb, x, f));
    fd.push_back(frame_from(db, y, f));
  }
  cg::testing::TempDir d;
  write_traj(d / "ref.h5", make_meta(N, "lj", "", 1.0), fr);
  write_traj(d / "def.h5", make_meta(N, "lj", "", 1.0), fd);
  const auto r = cg::testing::run(tool_cmd() + (d / "def.h5").string() + " --reference " + (d / "ref.h5").string() +
                                  " --set kernel.radius=2.5 --set grid.shape=[12,3,3] --set conformance.monotone_axis=x"
                                  " --set statistics.remove_drift=false -o " +
                                  (d / "m.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  auto f = h5::File::open_read(d / "m.h5");
  const auto qr = f.root().read<double>("conformance/monotone_reference_quantiles");
  const auto qd = f.root().read<double>("conformance/monotone_deformed_quantiles");
  ASSERT_EQ(qr.size(), N * 19);
  for (std::size_t i = 0; i < qr.size(); ++i) EXPECT_NEAR(qd[i], 1.2 * qr[i] + 0.3, 1e-10) << i;
  // monotone_axis without a reference is refused
  const auto bad =
      cg::testing::run(tool_cmd() + (d / "def.h5").string() +
                       " --set kernel.radius=2.5 --set conformance.monotone_axis=x -o " + (d / "n.h5").string());
  EXPECT_EQ(bad.status, 2);
  EXPECT_FALSE(fs::exists(d / "n.h5"));
}
