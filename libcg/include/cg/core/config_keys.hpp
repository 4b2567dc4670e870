#pragma once
// The configuration keys of a tool, declared once: name, type, default, unit, range and help.
// One table per tool (defined beside the code that reads the keys) produces the tool's --help key
// list, --print-config (annotated TOML of the defaults), --print-keys (the Markdown table in
// docs/tools/), and the checks a configuration gets before any work starts: every key declared,
// of its type, in its range, one of its choices. Bound to a Config (Config::bind), it is also
// where a key's default comes from: getters without a fallback return the declared default, and a
// fallback written at a call site must equal it (a std::logic_error otherwise: one default, one
// place).
#include <string>
#include <string_view>
#include <vector>

#include "cg/core/config.hpp"

namespace cg {

enum class KeyType {
  string,
  choice,  // a string from Key::choices
  real,    // a finite number
  integer,
  boolean,
  reals,          // an array of numbers
  integers,       // an array of integers
  strings,        // a string or an array of strings
  real_or_reals,  // a number or an array of numbers (e.g. one value per dimension)
  table,          // a table whose keys are checked by the code that reads it (e.g. a potential)
};

struct Key {
  std::string name;  // dotted path; a component "*" stands for any name (e.g. "wall.*.axis")
  KeyType type = KeyType::real;
  std::string fallback;  // the default as a TOML value ("5", "\"cosine\"", "[0, 0, 1]"); "" when none
  std::string note;      // the default in words when it is computed or absent ("required", "2 x spacing")
  std::string unit;      // the unit of the value in the body's unit system ("L", "T", "E/L^3"); "" when none
  Range range = Range::any();
  std::vector<std::string> choices;  // KeyType::choice
  std::string help;
};

class KeyTable {
 public:
  KeyTable(std::string tool, std::vector<Key> keys);

  const std::string& tool() const { return tool_; }
  const std::vector<Key>& keys() const { return keys_; }
  // The declaration of a dotted key: exact or through "*" components, or the table key above it;
  // nullptr when undeclared.
  const Key* find(std::string_view name) const;

  // Key list for --help: one line per key (name, type, default, unit, help).
  std::string help() const;
  // Every key as TOML under its table, with the default set (or commented out with its note when
  // it has none) and the unit, range and help as comments; parses back as a valid configuration.
  std::string print_config() const;
  // The Markdown table of docs/tools/<tool>.md.
  std::string markdown() const;

 private:
  std::string tool_;
  std::vector<Key> keys_;
};

// "a.b.c" -> {"a", "b", "c"} (an empty key gives one empty component).
std::vector<std::string> key_components(std::string_view key);
// "real", "integer", "string" ... as --help and the docs show a type.
std::string key_type_name(KeyType t);
// "> 0", "in [1, 40]", "" (no bound).
std::string range_description(const Range& r);

}  // namespace cg
