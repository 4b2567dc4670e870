#pragma once
// Configuration files (TOML) with strict checking: every key a stage reads is marked as used,
// and reject_unknown() refuses any key nobody read, naming file:line. Values are checked for
// type and range with messages of the form "spec.toml:12: key 'run.temperature': ...".
// Overrides "--set a.b=value" parse `value` as TOML (bare words are taken as strings).
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace cg {

class KeyTable;
struct Key;

struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;  // lo excluded
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true}; }
  static Range nonnegative() { return {0.0}; }
  static Range at_least(double v) { return {v}; }
  static Range between(double a, double b) { return {a, b}; }
  static Range any() { return {}; }
  bool bounded() const;
  bool operator==(const Range&) const = default;
};

class Config {
 public:
  Config();  // empty configuration
  static Config from_file(const std::filesystem::path& path);
  static Config from_string(const std::string& text, const std::string& source_name);

  // "a.b.c=value"; throws UsageError naming the option when malformed.
  void apply_override(const std::string& assignment);

  // Checks every key against the tool's key table (cg/core/config_keys.hpp) before any work:
  // declared, of its type, in its range, one of its choices (UsageError at the first offending
  // line). From then on getters without a fallback return the declared default, ranges and
  // choices come from the table, and reading an undeclared key or a call-site fallback that
  // differs from the declared default is a std::logic_error. `table` must outlive the Config.
  // (const like the getters, which also record which keys were read: copies share the binding.)
  void bind(const KeyTable& table) const;
  // bind(table) unless already bound to it (library entry points given a configuration by a tool
  // or a test); a configuration bound to another table is a std::logic_error.
  void ensure_bound(const KeyTable& table) const;
  const KeyTable* key_table() const;

  bool has(std::string_view key) const;
  // Required values (throw UsageError when missing or of the wrong type).
  std::string get_string(std::string_view key) const;
  double get_double(std::string_view key, Range r = Range::any()) const;
  std::int64_t get_int(std::string_view key, Range r = Range::any()) const;
  bool get_bool(std::string_view key) const;
  std::vector<double> get_doubles(std::string_view key, Range r = Range::any()) const;
  std::vector<std::int64_t> get_ints(std::string_view key, Range r = Range::any()) const;
  std::vector<std::string> get_strings(std::string_view key) const;
  // Optional values.
  std::string get_string(std::string_view key, const std::string& fallback) const;
  double get_double(std::string_view key, double fallback, Range r = Range::any()) const;
  std::int64_t get_int(std::string_view key, std::int64_t fallback, Range r = Range::any()) const;
  bool get_bool(std::string_view key, bool fallback) const;
  // A string that must be one of `choices` (bound: the table's when `choices` is empty).
  std::string get_choice(std::string_view key, const std::vector<std::string>& choices,
                         const std::string& fallback = "") const;
  std::string get_choice(std::string_view key) const { return get_choice(key, {}); }
  // A number or an array of numbers, as an array.
  std::vector<double> get_double_or_doubles(std::string_view key, Range r = Range::any()) const;

  // Keys directly below a table ("" for the top level), sorted.
  std::vector<std::string> keys(std::string_view table) const;
  // Mark a key (and everything below it) as used without reading it.
  void mark_used(std::string_view key) const;
  // Throw UsageError for the first key (by line) that was never read.
  void reject_unknown() const;

  // "file:line" of a key, or the file name when the key is absent.
  std::string where(std::string_view key) const;
  // Throw UsageError located at `key`.
  [[noreturn]] void fail(std::string_view key, const std::string& what) const;
  // The resolved configuration as TOML text (for provenance).
  std::string dump() const;
  // One table of it as standalone TOML text (its keys at the top level); UsageError when `table`
  // is not a table.
  std::string table_toml(std::string_view table) const;
  const std::string& source_name() const;

 private:
  Range range_of(std::string_view key, const Range& r) const;
  void check_fallback(std::string_view key, const std::string& fallback_toml) const;
  void check_declared_value(const std::string& key, const Key& k) const;

  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace cg
