#include "cg/potential/potential.hpp"

#include <filesystem>
#include <set>
#include <sstream>

#include "cg/core/error.hpp"
#include "styles.hpp"

namespace cg::potential {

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

std::unique_ptr<Potential> lj_cut(const Config& cfg, const std::string& p) {
  return detail::make_lj_cut(cfg.get_double(p + "epsilon", Range::positive()),
                             cfg.get_double(p + "sigma", Range::positive()),
                             cfg.get_double(p + "cutoff", Range::positive()), cfg.get_bool(p + "shift", false));
}
std::unique_ptr<Potential> morse(const Config& cfg, const std::string& p) {
  return detail::make_morse(cfg.get_double(p + "d0", Range::positive()), cfg.get_double(p + "alpha", Range::positive()),
                            cfg.get_double(p + "r0", Range::positive()),
                            cfg.get_double(p + "cutoff", Range::positive()), cfg.get_bool(p + "shift", false));
}
std::unique_ptr<Potential> harmonic(const Config& cfg, const std::string& p) {
  return detail::make_harmonic(cfg.get_double(p + "spring", Range::positive()),
                               cfg.get_double(p + "r0", Range::nonnegative()));
}
std::unique_ptr<Potential> table(const Config& cfg, const std::string& p) {
  return detail::make_table(resolve_file(cfg.get_string(p + "file")), cfg.get_string(p + "keyword"),
                            cfg.get_double(p + "cutoff", 0.0, Range::nonnegative()));
}
// eam, eam/alloy, eam/fs: the style is read again to tell them apart.
std::unique_ptr<Potential> eam(const Config& cfg, const std::string& p) {
  const std::string style = cfg.get_string(p + "style");
  const std::string file = resolve_file(cfg.get_string(p + "file"));
  std::vector<std::string> el;
  if (style != "eam") {
    if (!cfg.has(p + "elements"))
      cfg.fail(p + "elements", "required for " + style + " (one element name per atom type)");
    el = cfg.get_strings(p + "elements");
  } else if (cfg.has(p + "elements")) {
    cfg.get_strings(p + "elements");  // accepted and ignored: funcfl files hold one element
  }
  try {
    return detail::make_eam(style, file, el);
  } catch (const UsageError& e) {
    cfg.fail(p + "file", e.what());
  }
}
}  // namespace

const Registry<PotentialFactory>& potential_styles() {
  static const Registry<PotentialFactory> r(
      "potential style",
      {
          {"lj/cut", "[epsilon, sigma, cutoff, shift=false] Lennard-Jones 4 eps [(s/r)^12 - (s/r)^6], r < cutoff",
           lj_cut},
          {"morse", "[d0, alpha, r0, cutoff, shift=false] Morse d0 [e^{-2a(r-r0)} - 2 e^{-a(r-r0)}], r < cutoff",
           morse},
          {"harmonic", "[spring, r0] 1D chain spring mu/2 (r - r0)^2 between id-order neighbours", harmonic},
          {"table", "[file, keyword, cutoff] LAMMPS pair_style table file (cubic splines of e and f columns)", table},
          {"eam", "[file] EAM funcfl file (pair_style eam), LAMMPS tabulation", eam},
          {"eam/alloy", "[file, elements] EAM setfl file (pair_style eam/alloy), LAMMPS tabulation", eam},
          {"eam/fs", "[file, elements] Finnis-Sinclair EAM file (pair_style eam/fs), LAMMPS tabulation", eam},
      });
  return r;
}

std::string list_styles_text() { return potential_styles().list(); }

std::unique_ptr<Potential> make_potential(const Config& cfg, const std::string& prefix) {
  const std::string skey = prefix + "style";
  // Informational copies of the LAMMPS commands cg-md may store next to the parameters.
  for (const char* extra : {"pair_style", "pair_coeff", "pair_modify", "lammps", "units"})
    if (cfg.has(prefix + extra)) cfg.mark_used(prefix + extra);
  const std::string style = cfg.get_string(skey);
  if (const auto* e = potential_styles().find(style)) return e->make(cfg, prefix);
  if (non_central().count(style))
    cfg.fail(skey, "'" + style +
                       "' is a many-body potential with non-central forces; the Hardy stress and the "
                       "statistical bond model need central pair forces (supported: " +
                       potential_styles().known() + ")");
  cfg.fail(skey, "unknown potential style '" + style + "' (known: " + potential_styles().known() + ")");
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
