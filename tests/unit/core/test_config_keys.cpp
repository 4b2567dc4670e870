// cg::KeyTable bound to a cg::Config: checks before work, defaults from one place, generated docs.
#include <gtest/gtest.h>

#include <stdexcept>

#include "cg/core/config.hpp"
#include "cg/core/config_keys.hpp"
#include "cg/core/error.hpp"

using cg::Config;
using cg::Key;
using cg::KeyTable;
using cg::KeyType;
using cg::Range;

namespace {

const KeyTable& table() {
  static const KeyTable t(
      "cg-test",
      {
          {"spacing", KeyType::real_or_reals, "", "about 4 atoms per node", "L", Range::positive(), {}, "node spacing"},
          {"quadrature", KeyType::integer, "5", "", "", Range::between(1, 40), {}, "quadrature points"},
          {"weighting.kind", KeyType::choice, "\"cosine\"", "", "", {}, {"tophat", "cosine"}, "weighting function"},
          {"weighting.region", KeyType::reals, "", "2 x spacing", "L", Range::positive(), {}, "region widths"},
          {"wall.*.axis", KeyType::choice, "", "", "", {}, {"x", "y", "z"}, "normal"},
          {"wall.*.position", KeyType::real, "", "required", "L", {}, {}, "where"},
          {"potential", KeyType::table, "", "", "", {}, {}, "a potential"},
      });
  return t;
}

std::string usage_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const cg::UsageError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ConfigKeys, DefaultsComeFromTheTable) {
  Config c = Config::from_string("", "x.toml");
  c.bind(table());
  EXPECT_EQ(c.get_int("quadrature"), 5);
  EXPECT_EQ(c.get_choice("weighting.kind"), "cosine");
  EXPECT_THROW(c.get_double("spacing"), cg::UsageError);  // no fixed default: required when read
  c.reject_unknown();
}

TEST(ConfigKeys, CheckedBeforeAnyWorkWithFileAndLine) {
  // Unknown, mistyped, out-of-range and wrong-choice keys fail at bind(), naming file:line.
  const auto bind = [](const std::string& text) {
    return usage_error([&] {
      Config c = Config::from_string(text, "x.toml");
      c.bind(table());
    });
  };
  EXPECT_NE(bind("spacing = 1\nquadratur = 3\n").find("x.toml:2: key 'quadratur': unknown key"), std::string::npos);
  EXPECT_NE(bind("quadrature = 41\n").find("x.toml:1: key 'quadrature': must be in [1, 40]"), std::string::npos);
  EXPECT_NE(bind("quadrature = 2.5\n").find("expected an integer"), std::string::npos);
  EXPECT_NE(bind("[weighting]\nkind = \"box\"\n").find("x.toml:2: key 'weighting.kind': 'box' is not one of"),
            std::string::npos);
  EXPECT_NE(bind("spacing = -1\n").find("must be > 0"), std::string::npos);
  EXPECT_NE(bind("spacing = [1, nan]\n").find("finite"), std::string::npos);
  EXPECT_NE(bind("[wall.left]\naxis = \"w\"\n").find("key 'wall.left.axis'"), std::string::npos);
  // Accepted: wildcard tables, a table key's contents (its reader checks them), number or list.
  EXPECT_EQ(bind("spacing = [1, 2]\n[wall.left]\naxis = \"x\"\nposition = 3\n[potential]\nstyle = \"lj\"\n"), "");
  EXPECT_EQ(bind("spacing = 1.5\n"), "");
}

TEST(ConfigKeys, OneDefaultOnePlace) {
  Config c = Config::from_string("", "x.toml");
  c.bind(table());
  EXPECT_EQ(c.get_int("quadrature", 5), 5);                               // equal to the table's: fine
  EXPECT_THROW((void)c.get_int("quadrature", 6), std::logic_error);       // another default in the code
  EXPECT_THROW((void)c.get_double("undeclared", 1.0), std::logic_error);  // a key the table lacks
  EXPECT_THROW((void)c.get_choice("weighting.kind", {"tophat"}), std::logic_error);
  Config d = Config::from_string("spacing = 1.5\n[weighting]\nregion = [1, 2]\n", "y.toml");
  d.bind(table());
  EXPECT_EQ(d.get_double_or_doubles("spacing"), std::vector<double>{1.5});
  EXPECT_EQ(d.get_double_or_doubles("weighting.region"), (std::vector<double>{1, 2}));
}

TEST(ConfigKeys, PrintConfigParsesBackToTheDefaults) {
  const std::string text = table().print_config();
  Config c = Config::from_string(text, "printed.toml");
  c.bind(table());  // every printed key is declared and valid
  EXPECT_EQ(c.get_int("quadrature"), 5);
  EXPECT_TRUE(c.has("quadrature"));
  EXPECT_FALSE(c.has("spacing"));  // no fixed default: printed commented out with its note
  EXPECT_NE(text.find("# spacing = <about 4 atoms per node>"), std::string::npos) << text;
  EXPECT_NE(text.find("# [wall.*]"), std::string::npos) << text;
  const std::string md = table().markdown();
  EXPECT_NE(md.find("| `weighting.kind` | choice | \"cosine\" |  | one of tophat, cosine | weighting function |"),
            std::string::npos)
      << md;
}
