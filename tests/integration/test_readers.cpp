// The cg-md trajectory opens in h5py and in MDAnalysis' H5MD reader with the same atom count,
// frames, box and positions as our own reader sees; and memory does not grow with frames.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>

#include "cg/io/h5md.hpp"
#include "support/testing.hpp"

using cg::testing::run;
using cg::testing::TempDir;

namespace {
// Numbers following "key": [ in a one-line JSON object.
std::vector<double> json_numbers(const std::string& json, const std::string& key) {
  std::vector<double> v;
  auto p = json.find("\"" + key + "\"");
  if (p == std::string::npos) return v;
  p = json.find(':', p) + 1;
  while (json[p] == ' ') ++p;
  const bool list = json[p] == '[';
  if (list) ++p;
  while (true) {
    char* end = nullptr;
    v.push_back(std::strtod(json.c_str() + p, &end));
    p = static_cast<std::size_t>(end - json.c_str());
    while (json[p] == ' ') ++p;
    if (!list || json[p] != ',') break;
    ++p;
  }
  return v;
}
}  // namespace

TEST(Readers, H5pyAndMdanalysisSeeTheSameTrajectory) {
  TempDir d;
  const std::string spec =
      "units=\"metal\"\nmasses=[63.546]\n[lattice]\nstyle=\"fcc\"\nconstant=3.615\n"
      "replicate=[3,3,3]\n[potential]\nstyle=\"eam\"\nfile=\"Cu_u3.eam\"\n[strain]\nxy=0.05\n"
      "[run]\ntemperature=100.0\nensemble=\"nve\"\nproduction_steps=20\nsample_every=10\n";
  d.write("s.toml", spec);
  ASSERT_EQ(
      run(cg::testing::tool("cg-md").string() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "t.h5").string())
          .status,
      0);
  const auto r =
      run("/usr/bin/python3 " + (cg::testing::source_dir() / "tests/integration/python/check_traj.py").string() + " " +
          (d / "t.h5").string());
  ASSERT_EQ(r.status, 0) << r.err;
  cg::io::H5mdReader t(d / "t.h5");
  const auto last = t.frame(t.frames() - 1);
  EXPECT_EQ(json_numbers(r.out, "h5py_shape"), (std::vector<double>{3, 108, 3}));
  EXPECT_EQ(json_numbers(r.out, "mda_n_atoms")[0], 108);
  EXPECT_EQ(json_numbers(r.out, "mda_n_frames")[0], 3);
  const auto mx = json_numbers(r.out, "mda_last_x0"), hx = json_numbers(r.out, "h5py_last_x0");
  for (int k = 0; k < 3; ++k) {
    EXPECT_DOUBLE_EQ(hx[k], last.x[k]);
    EXPECT_NEAR(mx[k], last.x[k], 1e-5 * std::abs(last.x[k]) + 1e-6);  // MDAnalysis stores float32
  }
  // MDAnalysis' cell: lengths |a|, |b|, |c| and angles; the box is triclinic (xy = 0.05 ly).
  const auto dim = json_numbers(r.out, "mda_dimensions");
  const double a = 3 * 3.615;
  EXPECT_NEAR(dim[0], a, 1e-4);
  EXPECT_NEAR(dim[1], std::hypot(0.05 * a, a), 1e-4);
  EXPECT_NEAR(dim[5], std::acos(0.05 / std::hypot(0.05, 1.0)) * 180 / M_PI, 1e-3);  // gamma
  EXPECT_NEAR(json_numbers(r.out, "mda_temperature")[0], last.thermo.temperature, 1e-9 * last.thermo.temperature);
  EXPECT_EQ(json_numbers(r.out, "h5py_edges0")[3], 0.05 * a);
}

// Streaming: 25x more frames (61 MB of trajectory more) must not raise cg-md's peak memory
// by more than 15 MB. A writer that kept frames in memory would grow by the full 61 MB.
TEST(Readers, CgMdMemoryDoesNotGrowWithFrames) {
  TempDir d;
  auto peak_rss_mb = [&](int frames) {
    const std::string spec =
        "units=\"lj\"\nmasses=[1.0]\n[lattice]\nstyle=\"fcc\"\ndensity=1.0\nreplicate=[8,8,8]\n"
        "[potential]\nstyle=\"lj/cut\"\nepsilon=1.0\nsigma=1.0\n[run]\ntemperature=0.1\n"
        "production_steps=" +
        std::to_string(frames) + "\nsample_every=1\n";
    d.write("s.toml", spec);
    // Each measurement in a fresh child shell: ru_maxrss of the largest child of that shell.
    const auto r =
        run("python3 -c \"import resource,subprocess,sys; subprocess.run(sys.argv[1:], check=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\" " +
            cg::testing::tool("cg-md").string() + " -q -c " + (d / "s.toml").string() + " -o " + (d / "t.h5").string());
    EXPECT_EQ(r.status, 0) << r.err;
    return std::atof(r.out.c_str()) / 1024.0;
  };
  const double small = peak_rss_mb(20), big = peak_rss_mb(500);
  EXPECT_LT(big - small, 15.0) << "peak RSS " << small << " MB for 21 frames, " << big << " MB for 501";
  cg::io::H5mdReader t(d / "t.h5");
  EXPECT_EQ(t.frames(), 501u);
}
