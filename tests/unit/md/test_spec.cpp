// cg-md spec validation: every mistake is caught before LAMMPS, naming file:line and key.
#include <gtest/gtest.h>

#include <cmath>

#include "cg/core/error.hpp"
#include "cg/md/run.hpp"
#include "cg/md/spec.hpp"

using cg::Config;

namespace {

const std::string kBase = R"(units = "lj"
masses = [1.0]
[lattice]
style = "fcc"
constant = 1.6
replicate = [2, 2, 2]
[potential]
style = "lj/cut"
epsilon = 1.0
sigma = 1.0
[run]
temperature = 0.1
production_steps = 100
sample_every = 10
)";

std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    auto c = Config::from_string(text, "spec.toml");
    for (const auto& s : sets) c.apply_override(s);
    (void)cg::md::parse_md_spec(c);
  } catch (const cg::UsageError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(MdSpec, ParsesTheBaseSpec) {
  const auto s = cg::md::parse_md_spec(Config::from_string(kBase, "spec.toml"));
  EXPECT_EQ(s.natoms(), 32);
  EXPECT_EQ(s.frames(), 11);
  EXPECT_DOUBLE_EQ(s.a, 1.6);
  EXPECT_DOUBLE_EQ(s.potential.cutoff, 2.5);
  const auto d = cg::md::parse_md_spec(Config::from_string(cg::md::default_md_spec(), "defaults"));
  EXPECT_NEAR(d.a, std::cbrt(4.0), 1e-15);  // density 1 of fcc
}

TEST(MdSpec, RejectsMistakesWithLocation) {
  EXPECT_NE(error_of(kBase + "tempreature = 1\n").find("spec.toml:15: key 'run.tempreature': unknown key"),
            std::string::npos);
  EXPECT_NE(error_of(kBase, {"run.temperature=-1"}).find("must be >= 0"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"run.production_steps=\"ten\""}).find("expected an integer, got a string"),
            std::string::npos);
  EXPECT_NE(error_of(kBase, {"lattice.replicate=[0,2,2]"}).find("zero atoms"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"lattice.style=hcp"}).find("'hcp' is not one of"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"run.sample_every=7"}).find("must divide"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"masses=[1.0, 2.0]"}).find("expected 1 mass"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"lattice.density=1.0"}).find("exactly one of"), std::string::npos);
  EXPECT_NE(error_of(kBase, {"run.ensemble=nvt", "run.temperature=0"}).find("temperature > 0"), std::string::npos);
}

TEST(MdSpec, PotentialFilesAreCheckedBeforeLammps) {
  const std::string eam = R"(units = "metal"
masses = [63.546]
[lattice]
style = "fcc"
constant = 3.615
replicate = [2, 2, 2]
[potential]
style = "eam/alloy"
file = "no_such_file.eam.alloy"
elements = ["Cu"]
)";
  const auto m = error_of(eam);
  EXPECT_NE(m.find("spec.toml:9: key 'potential.file': no such potential file 'no_such_file.eam.alloy'"),
            std::string::npos)
      << m;
  // The OS package's Cu file is found by name in the LAMMPS potentials folder.
  EXPECT_EQ(error_of(eam, {"potential.file=Cu_mishin1.eam.alloy"}), "");
  EXPECT_NE(error_of(eam, {"potential.file=Cu_mishin1.eam.alloy", "potential.elements=[\"Al\"]"})
                .find("element 'Al' is not in"),
            std::string::npos);
  EXPECT_NE(error_of(eam, {"units=lj"}).find("metal units"), std::string::npos);
}

TEST(MdSpec, ChainSetupUsesHalfTheSpringForLammpsHarmonic) {
  const std::string chain = R"(units = "lj"
masses = [1.0]
[lattice]
style = "chain"
constant = 1.0
replicate = [10]
[potential]
style = "harmonic"
spring = 3.0
)";
  const auto s = cg::md::parse_md_spec(Config::from_string(chain, "c.toml"));
  EXPECT_EQ(s.natoms(), 10);
  const auto cmds = cg::md::setup_commands(s, "chain.data");
  EXPECT_NE(std::find(cmds.begin(), cmds.end(), "bond_coeff 1 1.5 1"), cmds.end());
  EXPECT_NE(error_of(chain, {"strain.xy=0.1"}).find("only be strained along x"), std::string::npos);
}
