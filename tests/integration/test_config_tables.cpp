// Every tool's configuration key table (cg/core/config_keys.hpp): its --print-config output is a
// configuration the tool accepts, every declared default is of its type and in its range, the
// tables in docs/tools/ are the tool's --print-keys output, and the tools print them.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "cg/body/keys.hpp"
#include "cg/core/config.hpp"
#include "cg/density/keys.hpp"
#include "cg/dispersion/keys.hpp"
#include "cg/export/keys.hpp"
#include "cg/homogenize/keys.hpp"
#include "cg/md/keys.hpp"
#include "cg/pd/keys.hpp"
#include "cg/rescale/keys.hpp"
#include "support/testing.hpp"

namespace {

struct ToolTable {
  const char* doc;   // docs/tools/<doc>.md
  const char* flag;  // the tool's flag printing it
  const cg::KeyTable& (*table)();
};

const std::vector<ToolTable>& tables() {
  static const std::vector<ToolTable> t = {
      {"cg-md", "--print-keys", cg::md::spec_keys},
      {"cg-md", "--list-import-keys", cg::md::import_keys},
      {"cg-density", "--print-keys", cg::density::config_keys},
      {"cg-body", "--print-keys", cg::body::config_keys},
      {"cg-homogenize", "--print-keys", cg::homogenize::config_keys},
      {"cg-rescale", "--print-keys", cg::rescale::config_keys},
      {"cg-pd", "--print-keys", cg::pd::config_keys},
      {"cg-dispersion", "--print-keys", cg::dispersion::config_keys},
      {"cg-export", "--print-keys", cg::exporter::config_keys},
  };
  return t;
}

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Reads a declared default through the getter of its type (type, range, choice are checked).
void read_default(const cg::Config& c, const cg::Key& k) {
  switch (k.type) {
    case cg::KeyType::string:
      (void)c.get_string(k.name);
      break;
    case cg::KeyType::choice:
      (void)c.get_choice(k.name);
      break;
    case cg::KeyType::real:
      (void)c.get_double(k.name);
      break;
    case cg::KeyType::integer:
      (void)c.get_int(k.name);
      break;
    case cg::KeyType::boolean:
      (void)c.get_bool(k.name);
      break;
    case cg::KeyType::reals:
      (void)c.get_doubles(k.name);
      break;
    case cg::KeyType::integers:
      (void)c.get_ints(k.name);
      break;
    case cg::KeyType::strings:
      (void)c.get_strings(k.name);
      break;
    case cg::KeyType::real_or_reals:
      (void)c.get_double_or_doubles(k.name);
      break;
    case cg::KeyType::table:
      break;
  }
}

}  // namespace

TEST(ConfigTables, PrintedConfigurationIsAcceptedAndDefaultsAreValid) {
  for (const auto& t : tables()) {
    const cg::KeyTable& keys = t.table();
    SCOPED_TRACE(keys.tool());
    const cg::Config c = cg::Config::from_string(keys.print_config(), keys.tool() + " --print-config");
    EXPECT_NO_THROW(c.bind(keys));
    for (const auto& k : keys.keys()) {
      if (k.fallback.empty() || k.name.find('*') != std::string::npos) continue;
      SCOPED_TRACE(k.name);
      EXPECT_TRUE(c.has(k.name)) << "a key with a default is printed set";
      EXPECT_NO_THROW(read_default(c, k));
    }
  }
}

TEST(ConfigTables, DocsHoldTheToolsKeyTables) {
  // docs/tools/<tool>.md carries each table between markers; tools/update-key-docs.sh writes them.
  for (const auto& t : tables()) {
    const std::string md = read(cg::testing::source_dir() / "docs" / "tools" / (std::string(t.doc) + ".md"));
    const std::string begin = std::string("<!-- keys:begin ") + t.flag + " -->\n", end = "<!-- keys:end -->";
    const auto a = md.find(begin);
    ASSERT_NE(a, std::string::npos) << t.doc << ".md lacks " << begin << "(run tools/update-key-docs.sh)";
    const auto b = md.find(end, a);
    ASSERT_NE(b, std::string::npos) << t.doc;
    EXPECT_EQ(md.substr(a + begin.size(), b - a - begin.size()), t.table().markdown())
        << t.doc << ".md is out of date: run tools/update-key-docs.sh build/release/bin";
  }
}

TEST(ConfigTables, ToolsPrintTheirTables) {
  for (const auto& t : tables()) {
    const auto r = cg::testing::run((cg::testing::bin_dir() / t.doc).string() + " " + t.flag);
    EXPECT_EQ(r.status, 0) << t.doc << " " << t.flag << ": " << r.err;
    EXPECT_EQ(r.out, t.table().markdown()) << t.doc << " " << t.flag;
  }
  // --print-config prints without the tool's required input, and the text parses back.
  const auto r = cg::testing::run((cg::testing::bin_dir() / "cg-rescale").string() + " --print-config");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, cg::rescale::config_keys().print_config());
}

TEST(ConfigTables, KeysAreCheckedBeforeTheInputIsRead) {
  // A misspelt key fails with its location before the (missing) input file is opened.
  const auto r =
      cg::testing::run((cg::testing::bin_dir() / "cg-rescale").string() + " no-such-body.h5 --set horizn=2 -o out.h5");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("key 'horizn': unknown key"), std::string::npos) << r.err;
}
