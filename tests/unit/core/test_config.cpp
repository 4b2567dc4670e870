// cg::Config: strict TOML with file:line errors and --set overrides.
#include <gtest/gtest.h>

#include "cg/core/config.hpp"
#include "cg/core/error.hpp"
#include "support/testing.hpp"

using cg::Config;
using cg::Range;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const cg::UsageError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, ReadsTypedValues) {
  const auto c = Config::from_string("a = 1\nb = 2.5\n[t]\ns = \"x\"\nv = [1, 2.0]\nflag = true\n", "spec.toml");
  EXPECT_EQ(c.get_int("a"), 1);
  EXPECT_DOUBLE_EQ(c.get_double("a"), 1.0);  // integers are numbers too
  EXPECT_DOUBLE_EQ(c.get_double("b"), 2.5);
  EXPECT_EQ(c.get_string("t.s"), "x");
  EXPECT_EQ(c.get_doubles("t.v"), (std::vector<double>{1.0, 2.0}));
  EXPECT_TRUE(c.get_bool("t.flag"));
  EXPECT_DOUBLE_EQ(c.get_double("missing", 7.0), 7.0);
}

TEST(Config, UnknownKeyNamesFileAndLine) {
  const auto c = Config::from_string("a = 1\n[run]\ntemprature = 3\n", "spec.toml");
  (void)c.get_int("a");
  const auto msg = error_of([&] { c.reject_unknown(); });
  EXPECT_NE(msg.find("spec.toml:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("run.temprature"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
}

TEST(Config, WrongTypeAndRange) {
  const auto c = Config::from_string("n = \"ten\"\nt = -1.0\n", "s.toml");
  auto m1 = error_of([&] { (void)c.get_int("n"); });
  EXPECT_NE(m1.find("s.toml:1"), std::string::npos) << m1;
  EXPECT_NE(m1.find("expected an integer, got a string"), std::string::npos) << m1;
  auto m2 = error_of([&] { (void)c.get_double("t", Range::nonnegative()); });
  EXPECT_NE(m2.find("s.toml:2"), std::string::npos) << m2;
  EXPECT_NE(m2.find("must be >= 0"), std::string::npos) << m2;
  auto m3 = error_of([&] { (void)c.get_double("absent"); });
  EXPECT_NE(m3.find("missing key 'absent'"), std::string::npos) << m3;
}

TEST(Config, SetOverridesParseTomlOrBareWords) {
  auto c = Config::from_string("[run]\ntemperature = 1.0\n", "s.toml");
  c.apply_override("run.temperature=0.25");
  c.apply_override("potential.style=lj/cut");
  c.apply_override("lattice.replicate=[2,3,4]");
  EXPECT_DOUBLE_EQ(c.get_double("run.temperature"), 0.25);
  EXPECT_EQ(c.get_string("potential.style"), "lj/cut");
  EXPECT_EQ(c.get_ints("lattice.replicate"), (std::vector<std::int64_t>{2, 3, 4}));
  EXPECT_THROW(c.apply_override("novalue"), cg::UsageError);
  // An overridden key that nobody reads is still reported, naming --set.
  c.apply_override("run.typo=1");
  const auto msg = error_of([&] { c.reject_unknown(); });
  EXPECT_NE(msg.find("run.typo"), std::string::npos) << msg;
}

TEST(Config, SyntaxErrorIsLocated) {
  const auto msg = error_of([] { (void)Config::from_string("a = 1\nb = = 2\n", "bad.toml"); });
  EXPECT_NE(msg.find("bad.toml:2"), std::string::npos) << msg;
}

// Found by fuzz_config: invalid UTF-8 in a literal string (' \x84 ') sent toml11 3.7.1 out of
// bounds (ASan: heap-buffer-overflow in its error path). Such text is refused before parsing,
// naming the line, column and byte; valid multi-byte UTF-8 still parses.
TEST(Config, RefusesTextThatIsNotUtf8) {
  const auto m1 = error_of([] { (void)Config::from_string("a = 1\nb = ' \x84 '\n", "bad.toml"); });
  EXPECT_NE(m1.find("bad.toml:2: not valid UTF-8 (byte 0x84 at column 7)"), std::string::npos) << m1;
  for (const char* bad : {"k = '\xC0\xAF'", "k = '\xED\xA0\x80'", "k = '\xF4\x90\x80\x80'", "k = '\xE2\x82'"})
    EXPECT_NE(error_of([&] { (void)Config::from_string(bad, "b.toml"); }).find("not valid UTF-8"), std::string::npos)
        << bad;  // overlong, surrogate, above U+10FFFF, truncated
  EXPECT_EQ(Config::from_string("k = '\xC3\x85 \xE2\x82\xAC \xF0\x9F\x98\x80'\n", "ok.toml").get_string("k"),
            "\xC3\x85 \xE2\x82\xAC \xF0\x9F\x98\x80");
  Config c;
  const auto m2 = error_of([&] { c.apply_override("x.name=\xFF"); });
  EXPECT_NE(m2.find("--set 'x.name':1: not valid UTF-8 (byte 0xFF at column 8)"), std::string::npos) << m2;
}

TEST(Config, ChoiceListsAlternatives) {
  const auto c = Config::from_string("e = \"nvx\"\n", "s.toml");
  const auto msg = error_of([&] { (void)c.get_choice("e", {"nve", "nvt"}); });
  EXPECT_NE(msg.find("'nvx' is not one of nve, nvt"), std::string::npos) << msg;
}
