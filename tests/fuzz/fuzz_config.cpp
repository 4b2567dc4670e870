// Fuzz target: TOML configurations (cg::Config, what every tool's -c/--set reads) and the key
// validation behind them: every key read as every type (each either returns a value or refuses
// it with a one-line UsageError naming the key), the cg-md spec, potential tables (the TOML
// written into traj.h5 / body.h5), `--set` overrides, and cg-pd run plans on lattice bodies.
// A number the reader accepts is finite.
#include <cmath>
#include <string>

#include "cg/core/config.hpp"
#include "cg/md/spec.hpp"
#include "cg/pd/run.hpp"
#include "cg/potential/potential.hpp"
#include "fuzz_support.hpp"

using cg::fuzz::finding;
using cg::fuzz::guarded;

namespace {

void walk(const cg::Config& c, const std::string& table, int depth) {
  if (depth > 8) return;
  for (const auto& k : c.keys(table)) {
    const std::string key = table.empty() ? k : table + "." + k;
    guarded([&] { (void)c.get_string(key); });
    guarded([&] {
      if (!std::isfinite(c.get_double(key))) finding("get_double accepted a non-finite number");
    });
    guarded([&] { (void)c.get_int(key, cg::Range::between(-5, 5)); });
    guarded([&] { (void)c.get_bool(key); });
    guarded([&] {
      for (double v : c.get_doubles(key, cg::Range::positive()))
        if (!(v > 0) || !std::isfinite(v)) finding("get_doubles accepted a value outside its range");
    });
    guarded([&] { (void)c.get_ints(key); });
    guarded([&] { (void)c.get_strings(key); });
    guarded([&] { (void)c.get_choice(key, {"a", "b"}); });
    guarded([&] { (void)c.table_toml(key); });
    (void)c.where(key);
    walk(c, key, depth + 1);
  }
}

// Files named by a configuration are opened by the readers under test; devices and /proc would
// make a test of the file system, not of the parser.
bool names_special_files(const std::string& text) {
  return text.find("/dev") != std::string::npos || text.find("/proc") != std::string::npos ||
         text.find("/sys") != std::string::npos;
}

// A cg-pd plan only on small lattice bodies (the fuzzer should exercise key validation, not
// build a legitimately huge body): at most ~20^3 sites, horizon at most 4 spacings.
bool small_lattice(const cg::Config& c) {
  try {
    if (c.get_string("body.source") != "lattice") return false;
    const double a = c.get_double("body.spacing", cg::Range::positive());
    double extent = 0;
    for (const char* k : {"body.lo", "body.hi", "body.center"})
      if (c.has(k))
        for (double v : c.get_doubles(k)) extent = std::max(extent, std::abs(v));
    if (c.has("body.radius")) extent = std::max(extent, c.get_double("body.radius"));
    const double horizon = c.has("model.horizon") ? c.get_double("model.horizon") : 0.0;
    return extent / a < 10 && horizon / a < 4;
  } catch (const cg::Error&) {
    return false;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (names_special_files(text)) return 0;
  guarded([&] {
    const cg::Config c = cg::Config::from_string(text, "fuzz.toml");
    walk(c, "", 0);
    (void)c.dump();
    c.reject_unknown();  // every key was read above
  });
  guarded([&] {
    cg::Config c;
    c.apply_override(text.substr(0, text.find('\n')));
    (void)c.dump();
  });
  guarded([&] { (void)cg::md::parse_md_spec(cg::Config::from_string(text, "fuzz.toml")); });
  guarded([&] { (void)cg::potential::make_potential_from_toml(text, "fuzz.toml"); });
  guarded([&] {
    const cg::Config c = cg::Config::from_string(text, "fuzz.toml");
    if (small_lattice(c)) (void)cg::pd::plan_from_config(c);
  });
  return 0;
}
