// The tools cg-body -> cg-homogenize -> cg-rescale as subprocesses: the pipeline keeps the
// homogeneous strain energy and records history/provenance; bad input gives one error line,
// exit status 2 and no output file.
#include <gtest/gtest.h>

#include <sstream>

#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/io/h5md.hpp"
#include "support/testing.hpp"

using namespace cg;
namespace fs = std::filesystem;

namespace {
const double kA = 1.5874010519681994;

// A one-frame H5MD trajectory of a perfect fcc LJ crystal (n^3 cells) with its potential.
void write_traj(const fs::path& p, int n, const std::string& units = "lj") {
  TrajectoryMeta m;
  m.units = units;
  m.potential = "style='lj/cut'\nepsilon=1.0\nsigma=1.0\ncutoff=2.0\n";
  Frame f;
  f.box.len = {n * kA, n * kA, n * kA};
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  std::int64_t id = 1;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis) {
          f.x.insert(f.x.end(), {(i + b[0]) * kA, (j + b[1]) * kA, (k + b[2]) * kA});
          m.id.push_back(id++);
          m.species.push_back(1);
          m.mass.push_back(1.0);
        }
  f.image.assign(f.x.size(), 0);
  io::H5mdOptions opt;
  opt.velocities = false;
  opt.thermo = false;
  io::H5mdWriter w(p, m, opt);
  w.append(f);
  w.finish(io::make_provenance("test", {"test"}));
}

// A density.h5 as cg-density writes it (docs/schemas/density.md of the density branch), with
// small isotropic covariances and no potential (it then comes from --trajectory).
void write_density(const fs::path& p, int n) {
  h5::File f = h5::File::create(p);
  const auto& r = f.root();
  r.set_attr("schema_version", std::int64_t{1});
  r.set_attr("creator", std::string("cg-density"));
  r.set_attr("units", std::string("lj"));
  const std::size_t N = 4 * static_cast<std::size_t>(n * n * n);
  std::vector<double> x, cov(9 * N, 0.0), mass(N, 1.0);
  std::vector<std::int32_t> sp(N, 1);
  const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const auto& b : basis) x.insert(x.end(), {(i + b[0]) * kA, (j + b[1]) * kA, (k + b[2]) * kA});
  for (std::size_t a = 0; a < N; ++a)
    for (int c = 0; c < 3; ++c) cov[9 * a + 4 * c] = 4e-4;
  const auto at = r.create("atoms");
  at.write("mean_position", x, {N, 3});
  at.write("covariance", cov, {N, 3, 3});
  at.write("mass", mass);
  at.write("species", sp);
  const auto bx = r.create("box");
  bx.write("edges", std::vector<double>{n * kA, 0, 0, 0, n * kA, 0, 0, 0, n * kA}, {3, 3});
  bx.write("offset", std::vector<double>{0, 0, 0}, {3});
  bx.write("periodic", std::vector<std::uint8_t>{1, 1, 1}, {3});
  const auto par = r.create("parameters");
  par.write_string("units", "lj");
  par.write_scalar<std::int64_t>("dimension", 3);
}

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// A failed run: exit status 2, exactly one line on stderr naming the problem, no output.
void expect_usage_failure(const cg::testing::RunResult& r, const fs::path& out, const std::string& needle) {
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(cg::testing::count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}
}  // namespace

TEST(body_Tools, PipelineKeepsEnergyAndRecordsHistory) {
  cg::testing::TempDir d;
  write_traj(d / "traj.h5", 3);
  const auto body = cg::testing::tool("cg-body"), hom = cg::testing::tool("cg-homogenize"),
             res = cg::testing::tool("cg-rescale");
  auto r = cg::testing::run(body.string() + " " + q(d / "traj.h5") + " -q -o " + q(d / "body.h5"));
  ASSERT_EQ(r.status, 0) << r.err;
  r = cg::testing::run(hom.string() + " " + q(d / "body.h5") + " -q --set spacing=" + std::to_string(kA / 2) +
                       " --set weighting.kind=cubic_spline --set weighting.region=" + std::to_string(kA) + " -o " +
                       q(d / "hom.h5"));
  ASSERT_EQ(r.status, 0) << r.err;
  r = cg::testing::run(res.string() + " " + q(d / "hom.h5") +
                       " --set horizon=4.0 --set fracture_energy=0.5 --parameters " + q(d / "pd.toml") + " -o " +
                       q(d / "res.h5"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("pmb_c = "), std::string::npos) << r.out;
  EXPECT_NE(cg::testing::read_text(d / "pd.toml").find("s0 = "), std::string::npos);
  const body::Body a = body::read_body(d / "body.h5"), h = body::read_body(d / "hom.h5"),
                   s = body::read_body(d / "res.h5");
  EXPECT_EQ(a.history.size(), 1u);
  EXPECT_EQ(h.history.size(), 2u);
  EXPECT_EQ(s.history.size(), 3u);
  EXPECT_DOUBLE_EQ(s.horizon, 4.0);
  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();
  F(0, 0) = 1.02;
  F(1, 2) = 0.03;
  const double U = body::homogeneous_energy(a, F);
  EXPECT_NEAR(body::homogeneous_energy(h, F), U, 1e-10 * std::abs(U));
  EXPECT_NEAR(body::homogeneous_energy(s, F), U, 1e-10 * std::abs(U));
  h5::File f = h5::File::open_read(d / "res.h5");
  const auto prov = io::read_provenance(f.root());
  EXPECT_EQ(prov.tool, "cg-rescale");
}

TEST(body_Tools, DensityInputWithTrajectoryPotential) {
  cg::testing::TempDir d;
  write_traj(d / "traj.h5", 2);
  write_density(d / "density.h5", 2);
  const auto r = cg::testing::run(cg::testing::tool("cg-body").string() + " " + q(d / "density.h5") + " --trajectory " +
                                  q(d / "traj.h5") + " --set quadrature=3 -q -o " + q(d / "body.h5"));
  ASSERT_EQ(r.status, 0) << r.err;
  const body::Body b = body::read_body(d / "body.h5");
  EXPECT_EQ(b.nodes(), 32u);
  EXPECT_NEAR(b.family[0].cov[0], 8e-4, 1e-15);  // S_i + S_j
  EXPECT_GT(b.horizon, 2.0);                     // cutoff + thermal margin
  h5::File f = h5::File::open_read(d / "body.h5");
  EXPECT_EQ(io::read_provenance(f.root()).inputs.size(), 2u);
}

TEST(body_Tools, BadInputGivesOneLineExitTwoAndNoOutput) {
  cg::testing::TempDir d;
  write_traj(d / "traj.h5", 2);
  write_traj(d / "metal.h5", 2, "metal");
  write_traj(d / "big.h5", 3);
  const auto body = cg::testing::tool("cg-body"), hom = cg::testing::tool("cg-homogenize"),
             res = cg::testing::tool("cg-rescale");
  // horizon below the node spacing (nearest neighbours at 1.12)
  expect_usage_failure(
      cg::testing::run(body.string() + " " + q(d / "traj.h5") + " --set horizon=0.9 -o " + q(d / "b.h5")), d / "b.h5",
      "node spacing");
  // mismatched units and atom sets between the statistics and the trajectory
  expect_usage_failure(cg::testing::run(body.string() + " " + q(d / "traj.h5") + " --trajectory " + q(d / "metal.h5") +
                                        " -o " + q(d / "b.h5")),
                       d / "b.h5", "units mismatch");
  expect_usage_failure(cg::testing::run(body.string() + " " + q(d / "traj.h5") + " --trajectory " + q(d / "big.h5") +
                                        " -o " + q(d / "b.h5")),
                       d / "b.h5", "atom sets differ");
  // unknown key
  expect_usage_failure(cg::testing::run(body.string() + " " + q(d / "traj.h5") + " --set horizn=3 -o " + q(d / "b.h5")),
                       d / "b.h5", "horizn");
  ASSERT_EQ(cg::testing::run(body.string() + " " + q(d / "traj.h5") + " -q -o " + q(d / "body.h5")).status, 0);
  // a weighting function that does not integrate to 1
  expect_usage_failure(cg::testing::run(hom.string() + " " + q(d / "body.h5") +
                                        " --set spacing=0.7937005259840997 --set weighting.kind=table"
                                        " --set 'weighting.s=[0.0,1.0]' --set 'weighting.phi=[1.0,1.0]' -o " +
                                        q(d / "h.h5")),
                       d / "h.h5", "integrates to");
  ASSERT_EQ(cg::testing::run(hom.string() + " " + q(d / "body.h5") + " -q --set spacing=0.7937005259840997 -o " +
                             q(d / "hom.h5"))
                .status,
            0);
  // new horizon below the node spacing
  expect_usage_failure(
      cg::testing::run(res.string() + " " + q(d / "hom.h5") + " --set horizon=0.5 -o " + q(d / "r.h5")), d / "r.h5",
      "node spacing");
  // rescaling an atomistic body is refused
  expect_usage_failure(cg::testing::run(res.string() + " " + q(d / "body.h5") + " --set horizon=3 -o " + q(d / "r.h5")),
                       d / "r.h5", "cg-homogenize first");
  // not a body file: runtime error, exit 1
  const auto r = cg::testing::run(hom.string() + " " + q(d / "traj.h5") + " --set spacing=0.79 -o " + q(d / "h.h5"));
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(cg::testing::count_lines(r.err), 1) << r.err;
  EXPECT_FALSE(fs::exists(d / "h.h5"));
  std::vector<std::string> left = cg::testing::list_dir(d.path());
  for (const auto& n : left) EXPECT_EQ(n.find(".tmp"), std::string::npos) << n;
}
