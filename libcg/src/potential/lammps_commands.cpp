// LAMMPS pair commands -> the cg::potential TOML table (potential.hpp).
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/potential/potential.hpp"

namespace cg::potential {

namespace {

std::vector<std::string> words(const std::string& line) {
  std::istringstream s(line.substr(0, line.find('#')));
  std::vector<std::string> w;
  for (std::string t; s >> t;) w.push_back(t);
  return w;
}

double number(const std::string& s, const std::string& where) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0') throw UsageError(where + ": '" + s + "' is not a number");
  return v;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }
std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

// The pair_coeff applies to every type pair: "* *", or "1 1" in a one-type system.
void all_types(const std::vector<std::string>& c, const std::string& where) {
  if (c.size() < 3 || !((c[1] == "*" && c[2] == "*") || (c[1] == "1" && c[2] == "1")))
    throw UsageError(where + ": only 'pair_coeff * * ...' (one set of parameters for every type pair) is supported");
}

}  // namespace

std::string toml_from_lammps(const std::vector<std::string>& lines, const std::string& source) {
  std::vector<std::string> style, modify;
  std::vector<std::vector<std::string>> coeffs;
  std::string where_style, where_coeff;
  for (std::size_t n = 0; n < lines.size(); ++n) {
    const auto w = words(lines[n]);
    const std::string where = source + ":" + std::to_string(n + 1);
    if (w.empty()) continue;
    if (w[0] == "pair_style") {
      style = w;
      where_style = where;
      coeffs.clear();
    } else if (w[0] == "pair_coeff") {
      coeffs.push_back(w);
      where_coeff = where;
    } else if (w[0] == "pair_modify") {
      modify = w;
    }
  }
  if (style.size() < 2) throw UsageError(source + ": no 'pair_style' command");
  if (coeffs.empty()) throw UsageError(where_style + ": no 'pair_coeff' command after 'pair_style " + style[1] + "'");
  if (coeffs.size() > 1)
    throw UsageError(where_coeff + ": several pair_coeff commands (one for every type pair is supported)");
  const auto& c = coeffs.front();
  all_types(c, where_coeff);
  bool shift = false;
  for (std::size_t k = 1; k + 1 < modify.size(); ++k)
    if (modify[k] == "shift") shift = modify[k + 1] == "yes";
  const std::string& s = style[1];
  std::ostringstream t;
  t << "style = " << quoted(s) << "\n";
  auto arg = [&](std::size_t k, const char* what) -> const std::string& {
    if (c.size() <= k) throw UsageError(where_coeff + ": pair_coeff for " + s + " needs " + what);
    return c[k];
  };
  if (s == "lj/cut" || s == "morse") {
    if (style.size() < 3) throw UsageError(where_style + ": pair_style " + s + " needs a global cutoff");
    const double global = number(style[2], where_style);
    if (s == "lj/cut") {
      t << "epsilon = " << num(number(arg(3, "epsilon sigma"), where_coeff))
        << "\nsigma = " << num(number(arg(4, "epsilon sigma"), where_coeff))
        << "\ncutoff = " << num(c.size() > 5 ? number(c[5], where_coeff) : global) << "\n";
    } else {
      t << "d0 = " << num(number(arg(3, "d0 alpha r0"), where_coeff))
        << "\nalpha = " << num(number(arg(4, "d0 alpha r0"), where_coeff))
        << "\nr0 = " << num(number(arg(5, "d0 alpha r0"), where_coeff))
        << "\ncutoff = " << num(c.size() > 6 ? number(c[6], where_coeff) : global) << "\n";
    }
    t << "shift = " << (shift ? "true" : "false") << "\n";
  } else if (s == "eam") {
    t << "file = " << quoted(arg(3, "a funcfl file")) << "\n";
  } else if (s == "eam/alloy" || s == "eam/fs") {
    t << "file = " << quoted(arg(3, "a setfl file and one element per type")) << "\nelements = [";
    if (c.size() < 5) throw UsageError(where_coeff + ": pair_coeff for " + s + " needs one element name per atom type");
    for (std::size_t k = 4; k < c.size(); ++k) t << (k > 4 ? ", " : "") << quoted(c[k]);
    t << "]\n";
  } else if (s == "table") {
    if (style.size() < 4 || style[2] != "linear")
      throw UsageError(where_style +
                       ": 'pair_style table linear N' is supported (the table is read with cubic splines)");
    t << "file = " << quoted(arg(3, "a file and a keyword")) << "\nkeyword = " << quoted(arg(4, "a file and a keyword"))
      << "\n";
    if (c.size() > 5) t << "cutoff = " << num(number(c[5], where_coeff)) << "\n";
  } else {
    t.str("");
    t << "style = " << quoted(s) << "\n";  // make_potential names what is wrong with it
  }
  // Validate now: the table must build (files found, parameters in range).
  const std::string text = t.str();
  try {
    make_potential_from_toml(text, where_style);
  } catch (const UsageError&) {
    throw;
  } catch (const Error& e) {
    throw UsageError(where_coeff + ": " + e.what());  // a file that cannot be read is a bad argument
  }
  return text;
}

std::vector<std::string> pair_commands_of_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError(path + ": cannot open");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    const auto w = words(line);
    out.push_back(!w.empty() && (w[0] == "pair_style" || w[0] == "pair_coeff" || w[0] == "pair_modify") ? line : "");
  }
  return out;
}

}  // namespace cg::potential
