#pragma once
// Errors of the toolchain. Every message names where the problem is (a file, a file:line,
// a configuration key or a command-line option) and what is wrong, in one line.
// Tools map UsageError to exit status 2 and every other cg::Error to exit status 1.
#include <stdexcept>
#include <string>

namespace cg {

// A runtime failure: unreadable or malformed data, a numerical failure, an I/O error.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

// The user asked for something invalid: a bad option, key, type or value in a spec.
class UsageError : public Error {
 public:
  explicit UsageError(const std::string& what) : Error(what) {}
};

// "where: what" with where empty allowed.
std::string located(const std::string& where, const std::string& what);

// A number as error messages print it: %.17g (nan, inf, -inf spelt so), so a message names the
// exact value that was refused.
std::string format_value(double v);

}  // namespace cg
