#include "cg/potential/potential.hpp"

#include <filesystem>
#include <set>
#include <sstream>

#include "cg/core/error.hpp"
#include "styles.hpp"

namespace cg::potential {

const std::vector<StyleInfo>& registered_styles() {
  static const std::vector<StyleInfo> s = {
      {"lj/cut", "epsilon, sigma, cutoff, shift=false", "Lennard-Jones 4 eps [(s/r)^12 - (s/r)^6], r < cutoff"},
      {"morse", "d0, alpha, r0, cutoff, shift=false", "Morse d0 [e^{-2a(r-r0)} - 2 e^{-a(r-r0)}], r < cutoff"},
      {"harmonic", "spring, r0", "1D chain spring mu/2 (r - r0)^2 between id-order neighbours"},
      {"table", "file, keyword, cutoff", "LAMMPS pair_style table file (cubic splines of e and f columns)"},
      {"eam", "file", "EAM funcfl file (pair_style eam), LAMMPS tabulation"},
      {"eam/alloy", "file, elements", "EAM setfl file (pair_style eam/alloy), LAMMPS tabulation"},
      {"eam/fs", "file, elements", "Finnis-Sinclair EAM file (pair_style eam/fs), LAMMPS tabulation"},
  };
  return s;
}

std::string list_styles_text() {
  std::ostringstream o;
  for (const auto& s : registered_styles()) o << s.style << "\t[" << s.keys << "]\t" << s.description << "\n";
  return o.str();
}

namespace {
// A potential file given by name only is looked up in LAMMPS' potentials folder (as cg-md does).
std::string resolve_file(const std::string& f) {
  namespace fs = std::filesystem;
  if (fs::exists(f) || fs::path(f).is_absolute()) return f;
  const fs::path alt = fs::path("/usr/share/lammps/potentials") / f;
  return fs::exists(alt) ? alt.string() : f;
}
const std::set<std::string>& non_central() {
  static const std::set<std::string> s = {"tersoff",       "sw",   "airebo",      "rebo",      "meam",   "meam/c",
                                          "bop",           "comb", "comb3",       "vashishta", "reaxff", "reax/c",
                                          "snap",          "gw",   "polymorphic", "adp",       "edip",   "lcbop",
                                          "nb3b/harmonic", "kim",  "pace",        "bop"};
  return s;
}
}  // namespace

std::unique_ptr<Potential> make_potential(const Config& cfg, const std::string& prefix) {
  const std::string skey = prefix + "style";
  // Informational copies of the LAMMPS commands cg-md may store next to the parameters.
  for (const char* extra : {"pair_style", "pair_coeff", "pair_modify", "lammps", "units"})
    if (cfg.has(prefix + extra)) cfg.mark_used(prefix + extra);
  const std::string style = cfg.get_string(skey);
  auto k = [&](const char* name) { return prefix + name; };
  std::unique_ptr<Potential> p;
  if (style == "lj/cut") {
    p = detail::make_lj_cut(cfg.get_double(k("epsilon"), Range::positive()),
                            cfg.get_double(k("sigma"), Range::positive()),
                            cfg.get_double(k("cutoff"), Range::positive()), cfg.get_bool(k("shift"), false));
  } else if (style == "morse") {
    p = detail::make_morse(cfg.get_double(k("d0"), Range::positive()), cfg.get_double(k("alpha"), Range::positive()),
                           cfg.get_double(k("r0"), Range::positive()), cfg.get_double(k("cutoff"), Range::positive()),
                           cfg.get_bool(k("shift"), false));
  } else if (style == "harmonic") {
    p = detail::make_harmonic(cfg.get_double(k("spring"), Range::positive()),
                              cfg.get_double(k("r0"), Range::nonnegative()));
  } else if (style == "table") {
    p = detail::make_table(resolve_file(cfg.get_string(k("file"))), cfg.get_string(k("keyword")),
                           cfg.get_double(k("cutoff"), 0.0, Range::nonnegative()));
  } else if (style == "eam" || style == "eam/alloy" || style == "eam/fs") {
    const std::string file = resolve_file(cfg.get_string(k("file")));
    std::vector<std::string> el;
    if (style != "eam") {
      if (!cfg.has(k("elements")))
        cfg.fail(k("elements"), "required for " + style + " (one element name per atom type)");
      el = cfg.get_strings(k("elements"));
    } else if (cfg.has(k("elements"))) {
      cfg.get_strings(k("elements"));  // accepted and ignored: funcfl files hold one element
    }
    try {
      p = detail::make_eam(style, file, el);
    } catch (const UsageError& e) {
      cfg.fail(k("file"), e.what());
    }
  } else if (non_central().count(style)) {
    cfg.fail(skey,
             "'" + style +
                 "' is a many-body potential with non-central forces; the Hardy stress and the "
                 "statistical bond model need central pair forces (supported: lj/cut, morse, harmonic, table, eam, "
                 "eam/alloy, eam/fs)");
  } else {
    std::string known;
    for (const auto& s : registered_styles()) known += (known.empty() ? "" : ", ") + s.style;
    cfg.fail(skey, "unknown potential style '" + style + "' (known: " + known + ")");
  }
  return p;
}

std::unique_ptr<Potential> make_potential_from_toml(const std::string& text, const std::string& source) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw UsageError(source + ": no potential recorded (empty table)");
  Config cfg = Config::from_string(text, source);
  const std::string prefix = (!cfg.has("style") && cfg.has("potential.style")) ? "potential." : "";
  auto p = make_potential(cfg, prefix);
  cfg.reject_unknown();
  p->set_toml(text);
  return p;
}

}  // namespace cg::potential
