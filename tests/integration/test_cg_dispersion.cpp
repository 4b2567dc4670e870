// cg-dispersion end to end: the atomistic chain (cg-md spec), its statistical body (cg-body),
// the homogenized and rescaled bodies (cg-homogenize, cg-rescale) and a PMB closed form in one
// comparison; the CSV contract, HDF5 with provenance, band.yaml (phonopy's reader), the PNG,
// and every kind of bad input with its exit status, one error line and no output left behind.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "cg/io/hdf5.hpp"
#include "cg/io/provenance.hpp"
#include "support/testing.hpp"

using cg::testing::count_lines;
using cg::testing::list_dir;
using cg::testing::run;
using cg::testing::TempDir;
using cg::testing::tool;

namespace {
std::string bin(const std::string& t) { return tool(t).string(); }

const char* kChain = R"(units = "lj"
masses = [2.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [32]
[potential]
style = "harmonic"
spring = 3.0
)";

// The chain's stages in a temporary folder: spec, T = 0 trajectory, body, homogenized, rescaled.
struct Case {
  TempDir d;
  Case() {
    d.write("chain.toml", kChain);
    auto ok = [](const cg::testing::RunResult& r) { ASSERT_EQ(r.status, 0) << r.err; };
    const std::string p = d.path().string() + "/";
    ok(run(bin("cg-md") + " -q -c " + p + "chain.toml -o " + p + "traj.h5"));
    ok(run(bin("cg-body") + " " + p + "traj.h5 -q --set frame=0 -o " + p + "body.h5"));
    ok(run(bin("cg-homogenize") + " " + p +
           "body.h5 -q --set spacing=0.25 --set weighting.kind=cosine --set weighting.region=1.3 -o " + p + "hom.h5"));
    ok(run(bin("cg-rescale") + " " + p + "hom.h5 -q --set horizon=2.0 -o " + p + "res.h5"));
    d.write("disp.toml", R"([path]
lattice = "chain"
points = 101
[source.atoms]
kind = "lattice_dynamics"
spec = ")" + p + R"(chain.toml"
[source.body]
kind = "body"
file = ")" + p + R"(body.h5"
[source.homogenized]
kind = "body"
file = ")" + p + R"(hom.h5"
[source.rescaled]
kind = "body"
file = ")" + p + R"(res.h5"
[source.pmb]
kind = "closed_form"
micromodulus = "pmb"
modulus = 3.0
density = 2.0
horizon = 1.4142135623730951
[compare]
reference = "atoms"
k_max = 1.0
)");
    std::filesystem::create_directories(d / "out");
  }
  std::string cmd(const std::string& extra = "") const {
    return bin("cg-dispersion") + " -c " + (d / "disp.toml").string() + " -o " + (d / "out/disp.csv").string() + " " +
           extra;
  }
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream s(line);
  std::string x;
  while (std::getline(s, x, ',')) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.push_back("");
  return f;
}
}  // namespace

TEST(CgDispersion, HelpVersionAndPlotScript) {
  const auto h = run(bin("cg-dispersion") + " --help");
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("Example:"), std::string::npos);
  EXPECT_NE(h.out.find("lattice_dynamics"), std::string::npos);
  const auto v = run(bin("cg-dispersion") + " --version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("cg-dispersion "), std::string::npos);
  const auto s = run(bin("cg-dispersion") + " --plot-script");
  EXPECT_EQ(s.status, 0);
  EXPECT_NE(s.out.find("import matplotlib"), std::string::npos);
}

// One command: the comparison table on stdout, CSV (header contract, one row per point and
// branch, finite values), HDF5 (schema_version, units, /comparison, /provenance with input
// hashes), a band.yaml per source readable by phonopy-bandplot, and a PNG.
TEST(CgDispersion, ComparesAtomsBodiesAndClosedFormInOneCall) {
  Case c;
  const auto r = run(c.cmd("-q"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("relative frequency errors against 'atoms'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rescaled"), std::string::npos);

  std::ifstream csv(c.d / "out/disp.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("source,path,k,branch,omega", 0), 0u) << header;
  const auto cols = split(header);
  std::map<std::string, int> rows;
  std::string line;
  while (std::getline(csv, line)) {
    const auto f = split(line);
    ASSERT_EQ(f.size(), cols.size()) << line;
    ++rows[f[0]];
    EXPECT_TRUE(std::isfinite(std::stod(f[2])) && std::isfinite(std::stod(f[4]))) << line;
    EXPECT_EQ(f[1], "G-X");
  }
  EXPECT_EQ(rows["atoms"], 101);
  EXPECT_EQ(rows["body"], 101);
  EXPECT_EQ(rows["homogenized"], 4 * 101);  // 4 nodes per period of the h/4 grid
  EXPECT_EQ(rows["pmb"], 101);

  const auto f = cg::h5::File::open_read(c.d / "out/disp.h5");
  EXPECT_EQ(f.root().attr_int("schema_version"), 1);
  EXPECT_EQ(f.root().attr_string("units"), "lj");
  const auto table = f.root().open("comparison").read<double>("max_rel_error");
  const auto src = f.root().open("comparison").read_strings("source");
  ASSERT_EQ(src.size(), table.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (src[i] == "body" || src[i] == "homogenized") {
      EXPECT_LT(table[i], 1e-10) << src[i];  // the chain's curve, kept
    }
    if (src[i] == "pmb") {
      EXPECT_LT(table[i], 1e-3);  // fourth-order matched: 4e-4 for |q| <= 1
    }
  }
  const auto prov = cg::io::read_provenance(f.root());
  EXPECT_EQ(prov.tool, "cg-dispersion");
  EXPECT_GE(prov.inputs.size(), 5u);

  for (const std::string s : {"atoms", "body", "homogenized", "rescaled", "pmb"}) {
    const auto y = c.d / ("out/disp." + s + ".band.yaml");
    ASSERT_TRUE(std::filesystem::exists(y)) << y;
    const auto py =
        run("/usr/bin/python3 -c \"import yaml,sys; d=yaml.safe_load(open(sys.argv[1])); "
            "assert d['nqpoint']==len(d['phonon'])==101; assert sum(d['segment_nqpoint'])==101\" " +
            y.string());
    EXPECT_EQ(py.status, 0) << py.err;
    if (s == "homogenized" && std::filesystem::exists("/usr/bin/phonopy-bandplot")) {  // phonopy's reader, 4 branches
      const auto pdf = c.d / ("bandplot." + s + ".pdf");
      const auto bp =
          run("cd " + c.d.path().string() + " && /usr/bin/phonopy-bandplot -o " + pdf.string() + " " + y.string());
      EXPECT_EQ(bp.status, 0) << bp.err;
      EXPECT_TRUE(std::filesystem::exists(pdf));
    }
  }
  std::ifstream png(c.d / "out/disp.png", std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(c.d / "out/disp.png"), 10000u);
}

// Usage errors exit 2, runtime errors exit 1; one line on stderr naming the key or file; the
// output folder stays empty (no partial table, HDF5, band.yaml or figure).
TEST(CgDispersion, BadInputOneLineExitStatusNoOutput) {
  Case c;
  struct Bad {
    std::string extra;
    int status;
    std::string says;
  };
  const std::vector<Bad> bad = {
      {"--set source.pmb.densty=1", 2, "source.pmb.densty"},                         // misspelt key
      {"--set source.pmb.density=nan", 2, "source.pmb.density"},                     // NaN is bad input
      {"--set source.pmb.units=metal", 2, "units"},                                  // mixed units
      {"--set source.body.file=nowhere.h5", 2, "nowhere.h5"},                        // missing file
      {"--set source.body.file=" + (c.d / "chain.toml").string(), 1, "chain.toml"},  // not a body.h5
      {"--set path.lattice=hcp", 2, "path.lattice"},
      {"--set compare.reference=nobody", 2, "compare.reference"},
      {"--set source.x.kind=phonons", 2, "source.x.kind"},
  };
  for (const auto& b : bad) {
    const auto r = run(c.cmd("-q " + b.extra));
    EXPECT_EQ(r.status, b.status) << b.extra << ": " << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(b.says), std::string::npos) << r.err;
    EXPECT_TRUE(list_dir(c.d / "out").empty()) << b.extra;
  }
  // The figure failing (no usable Python) fails the whole run, leaving nothing.
  const auto r = run("CG_PYTHON=/bin/false " + c.cmd("-q"));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_TRUE(list_dir(c.d / "out").empty());
  const auto nocfg = run(bin("cg-dispersion") + " -o " + (c.d / "out/x.csv").string());
  EXPECT_EQ(nocfg.status, 2);
  EXPECT_EQ(run(c.cmd("--no-such-option")).status, 2);
  // --no-figure does not need Python.
  const auto nf = run("CG_PYTHON=/bin/false " + c.cmd("-q --no-figure --no-band-yaml"));
  EXPECT_EQ(nf.status, 0) << nf.err;
  EXPECT_EQ(list_dir(c.d / "out").size(), 2u);  // csv + h5
}
