#include "cg/core/error.hpp"

#include <cstdio>

namespace cg {

std::string format_value(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string located(const std::string& where, const std::string& what) {
  return where.empty() ? what : where + ": " + what;
}

}  // namespace cg
