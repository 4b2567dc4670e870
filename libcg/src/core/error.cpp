#include "cg/core/error.hpp"

namespace cg {

std::string located(const std::string& where, const std::string& what) {
  return where.empty() ? what : where + ": " + what;
}

}  // namespace cg
