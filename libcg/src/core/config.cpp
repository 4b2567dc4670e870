#include "cg/core/config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>
#include <toml.hpp>

#include "cg/core/config_keys.hpp"
#include "cg/core/error.hpp"

namespace cg {

struct Config::Impl {
  toml::value root = toml::table{};
  std::string source = "<defaults>";
  std::set<std::string> used;
  const KeyTable* table = nullptr;
  std::map<std::string, toml::value> defaults;  // declared defaults, parsed when first read
  // The value of a key, or its declared default; marks it used; UsageError when missing.
  const toml::value& value(std::string_view key);
};

namespace {

const toml::value* find(const toml::value& root, std::string_view key) {
  if (key.empty()) return &root;
  const toml::value* v = &root;
  for (const auto& p : key_components(key)) {
    if (!v->is_table()) return nullptr;
    const auto& t = v->as_table();
    auto it = t.find(p);
    if (it == t.end()) return nullptr;
    v = &it->second;
  }
  return v;
}

std::string type_name(const toml::value& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return "a boolean";
    case toml::value_t::integer:
      return "an integer";
    case toml::value_t::floating:
      return "a number";
    case toml::value_t::string:
      return "a string";
    case toml::value_t::array:
      return "an array";
    case toml::value_t::table:
      return "a table";
    default:
      return "a date/time";
  }
}

std::string fmt_num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

std::string range_text(const Range& r) {
  const bool has_lo = std::isfinite(r.lo), has_hi = std::isfinite(r.hi);
  if (has_lo && has_hi) return "must be in [" + fmt_num(r.lo) + ", " + fmt_num(r.hi) + "]";
  if (has_lo) return std::string("must be ") + (r.lo_open ? "> " : ">= ") + fmt_num(r.lo);
  if (has_hi) return "must be <= " + fmt_num(r.hi);
  return "";
}

bool in_range(double x, const Range& r) {
  if (std::isnan(x)) return false;
  if (r.lo_open ? !(x > r.lo) : !(x >= r.lo)) return false;
  return x <= r.hi;
}

void collect_leaves(const toml::value& v, const std::string& prefix,
                    std::vector<std::pair<std::string, const toml::value*>>& out) {
  if (v.is_table()) {
    for (const auto& [k, child] : v.as_table()) collect_leaves(child, prefix.empty() ? k : prefix + "." + k, out);
  } else {
    out.emplace_back(prefix, &v);
  }
}

// Offset of the first byte that does not begin a valid UTF-8 sequence (RFC 3629: no overlong
// forms, no surrogates, nothing above U+10FFFF), or npos.
std::size_t invalid_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    const std::size_t len = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
    if (len == 0 || i + len > s.size()) return i;
    std::uint32_t cp = c & (0x7Fu >> len);
    for (std::size_t k = 1; k < len; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return i;
      cp = (cp << 6) | (d & 0x3Fu);
    }
    if ((len == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)))
      return i;
    i += len;
  }
  return std::string::npos;
}

// TOML is UTF-8 text. Refused before toml11 sees it: its error path for invalid UTF-8 in a
// string (toml11 3.7.1, parse_literal_string) rewinds a location with an iterator into another
// buffer and reads out of bounds (found by fuzz_config under ASan).
void require_utf8(const std::string& text, const std::string& name) {
  const std::size_t bad = invalid_utf8(text);
  if (bad == std::string::npos) return;
  const auto nl = bad == 0 ? std::string::npos : text.rfind('\n', bad - 1);
  const std::size_t line =
      1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(bad), '\n'));
  const std::size_t col = nl == std::string::npos ? bad + 1 : bad - nl;
  char byte[8];
  std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[bad]));
  throw UsageError(name + ":" + std::to_string(line) + ": not valid UTF-8 (byte " + byte + " at column " +
                   std::to_string(col) + "); a TOML file is UTF-8 text");
}

toml::value parse_text(const std::string& text, const std::string& name) {
  require_utf8(text, name);
  std::istringstream in(text);
  try {
    return toml::parse(in, name);
  } catch (const toml::syntax_error& e) {
    // toml11's message spans several lines; keep the first located line plus the reason.
    std::string msg = e.what();
    std::replace(msg.begin(), msg.end(), '\n', ' ');
    throw UsageError(name + ":" + std::to_string(e.location().line()) + ": TOML syntax error: " + msg);
  }
}

}  // namespace

Config::Config() : impl_(std::make_shared<Impl>()) {}

Config Config::from_string(const std::string& text, const std::string& source_name) {
  Config c;
  c.impl_->root = parse_text(text, source_name);
  c.impl_->source = source_name;
  return c;
}

Config Config::from_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(path.string() + ": cannot open configuration file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return from_string(ss.str(), path.string());
}

void Config::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError("--set '" + assignment + "': expected key=value");
  std::string key = assignment.substr(0, eq);
  std::string value = assignment.substr(eq + 1);
  key.erase(0, key.find_first_not_of(" \t"));
  key.erase(key.find_last_not_of(" \t") + 1);
  require_utf8(assignment, "--set '" + key + "'");
  toml::value parsed;
  try {
    std::istringstream in("v = " + value);
    parsed = toml::find(toml::parse(in, "--set " + key), "v");
  } catch (const std::exception&) {
    parsed = toml::value(value);  // a bare word such as lj/cut
  }
  auto parts = key_components(key);
  toml::value* v = &impl_->root;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!v->is_table()) throw UsageError("--set " + key + ": '" + parts[i] + "' is not a table");
    auto& t = v->as_table();
    if (t.find(parts[i]) == t.end()) t[parts[i]] = toml::table{};
    v = &t[parts[i]];
  }
  if (!v->is_table()) throw UsageError("--set " + key + ": parent is not a table");
  v->as_table()[parts.back()] = parsed;
}

void Config::check_declared_value(const std::string& key, const Key& k) const {
  switch (k.type) {
    case KeyType::string:
      (void)get_string(key);
      break;
    case KeyType::choice:
      (void)get_choice(key);
      break;
    case KeyType::real:
      (void)get_double(key);
      break;
    case KeyType::integer:
      (void)get_int(key);
      break;
    case KeyType::boolean:
      (void)get_bool(key);
      break;
    case KeyType::reals:
      (void)get_doubles(key);
      break;
    case KeyType::integers:
      (void)get_ints(key);
      break;
    case KeyType::strings:
      (void)get_strings(key);
      break;
    case KeyType::real_or_reals:
      (void)get_double_or_doubles(key);
      break;
    case KeyType::table:
      break;
  }
}

void Config::bind(const KeyTable& table) const {
  impl_->table = &table;
  std::vector<std::pair<std::string, const toml::value*>> leaves;
  collect_leaves(impl_->root, "", leaves);
  std::stable_sort(leaves.begin(), leaves.end(), [](const auto& a, const auto& b) {
    return a.second->location().line() < b.second->location().line();
  });
  const std::set<std::string> used = impl_->used;  // the checks below read keys without using them
  for (const auto& [key, v] : leaves) {
    const Key* k = table.find(key);
    if (k == nullptr) fail(key, "unknown key (misspelt, or not a key of " + table.tool() + ": see --print-config)");
    check_declared_value(key, *k);
  }
  impl_->used = used;
}

void Config::ensure_bound(const KeyTable& table) const {
  if (impl_->table == &table) return;
  if (impl_->table != nullptr)
    throw std::logic_error("configuration bound to the keys of " + impl_->table->tool() + " used by " + table.tool());
  bind(table);
}

const KeyTable* Config::key_table() const { return impl_->table; }

bool Config::has(std::string_view key) const { return find(impl_->root, key) != nullptr; }

std::string Config::where(std::string_view key) const {
  const toml::value* v = find(impl_->root, key);
  if (v) {
    const auto loc = v->location();
    if (loc.file_name().rfind("--set", 0) == 0) return "--set " + std::string(key);
    if (loc.line() > 0) return loc.file_name() + ":" + std::to_string(loc.line());
    if (!loc.file_name().empty() && loc.file_name() != "unknown file") return loc.file_name();
  }
  return impl_->source;
}

void Config::fail(std::string_view key, const std::string& what) const {
  throw UsageError(where(key) + ": key '" + std::string(key) + "': " + what);
}

namespace {
toml::value parse_value(const std::string& text, const std::string& what) {
  std::istringstream in("v = " + text);
  try {
    return toml::find(toml::parse(in, what), "v");
  } catch (const std::exception&) {
    throw std::logic_error(what + ": default '" + text + "' is not a TOML value");
  }
}
}  // namespace

// The declaration of a key read while a key table is bound (nullptr when none is bound).
static const Key* declared(const KeyTable* t, std::string_view key) {
  if (t == nullptr) return nullptr;
  const Key* k = t->find(key);
  if (k == nullptr)
    throw std::logic_error(t->tool() + " reads the key '" + std::string(key) + "' that its key table does not declare");
  return k;
}

const toml::value& Config::Impl::value(std::string_view key) {
  used.insert(std::string(key));
  if (const toml::value* v = find(root, key)) return *v;
  const Key* k = declared(table, key);
  if (k != nullptr && !k->fallback.empty() && k->type != KeyType::table) {  // "*" keys: per instance
    auto it = defaults.find(k->name);
    if (it == defaults.end())
      it = defaults.emplace(k->name, parse_value(k->fallback, table->tool() + " key " + k->name)).first;
    return it->second;
  }
  throw UsageError(source + ": missing key '" + std::string(key) + "'");
}

Range Config::range_of(std::string_view key, const Range& r) const {
  if (r.bounded()) return r;
  const Key* k = declared(impl_->table, key);
  return k != nullptr ? k->range : r;
}

// A call-site fallback must equal the declared default (one default, one place).
void Config::check_fallback(std::string_view key, const std::string& fallback_toml) const {
  const Key* k = declared(impl_->table, key);
  if (k == nullptr || k->fallback.empty()) return;
  const toml::value a = parse_value(k->fallback, "key " + k->name), b = parse_value(fallback_toml, "key " + k->name);
  const bool numbers = (a.is_floating() || a.is_integer()) && (b.is_floating() || b.is_integer());
  auto num = [](const toml::value& v) {
    return v.is_integer() ? static_cast<double>(v.as_integer()) : v.as_floating();
  };
  const bool same = numbers ? num(a) == num(b) : a == b;
  if (!same)
    throw std::logic_error(impl_->table->tool() + ": the code's default of '" + std::string(key) + "' (" +
                           fallback_toml + ") differs from its key table's (" + k->fallback + ")");
}

std::string Config::get_string(std::string_view key) const {
  const auto& v = impl_->value(key);
  if (!v.is_string()) fail(key, "expected a string, got " + type_name(v));
  return v.as_string().str;
}

double Config::get_double(std::string_view key, Range r) const {
  r = range_of(key, r);
  const auto& v = impl_->value(key);
  double x = 0;
  if (v.is_floating())
    x = v.as_floating();
  else if (v.is_integer())
    x = static_cast<double>(v.as_integer());
  else
    fail(key, "expected a number, got " + type_name(v));
  if (!std::isfinite(x)) fail(key, "must be a finite number (got " + fmt_num(x) + ")");
  if (!in_range(x, r)) fail(key, range_text(r) + " (got " + fmt_num(x) + ")");
  return x;
}

std::int64_t Config::get_int(std::string_view key, Range r) const {
  r = range_of(key, r);
  const auto& v = impl_->value(key);
  if (!v.is_integer()) fail(key, "expected an integer, got " + type_name(v));
  const auto x = v.as_integer();
  if (!in_range(static_cast<double>(x), r)) fail(key, range_text(r) + " (got " + std::to_string(x) + ")");
  return x;
}

bool Config::get_bool(std::string_view key) const {
  const auto& v = impl_->value(key);
  if (!v.is_boolean()) fail(key, "expected true or false, got " + type_name(v));
  return v.as_boolean();
}

std::vector<double> Config::get_doubles(std::string_view key, Range r) const {
  r = range_of(key, r);
  const auto& v = impl_->value(key);
  if (!v.is_array()) fail(key, "expected an array of numbers, got " + type_name(v));
  std::vector<double> out;
  for (const auto& e : v.as_array()) {
    double x = 0;
    if (e.is_floating())
      x = e.as_floating();
    else if (e.is_integer())
      x = static_cast<double>(e.as_integer());
    else
      fail(key, "expected an array of numbers, found " + type_name(e));
    if (!std::isfinite(x))
      fail(key, "element " + std::to_string(out.size()) + " must be a finite number (got " + fmt_num(x) + ")");
    if (!in_range(x, r)) fail(key, "every element " + range_text(r) + " (got " + fmt_num(x) + ")");
    out.push_back(x);
  }
  return out;
}

std::vector<std::int64_t> Config::get_ints(std::string_view key, Range r) const {
  r = range_of(key, r);
  const auto& v = impl_->value(key);
  if (!v.is_array()) fail(key, "expected an array of integers, got " + type_name(v));
  std::vector<std::int64_t> out;
  for (const auto& e : v.as_array()) {
    if (!e.is_integer()) fail(key, "expected an array of integers, found " + type_name(e));
    if (!in_range(static_cast<double>(e.as_integer()), r))
      fail(key, "every element " + range_text(r) + " (got " + std::to_string(e.as_integer()) + ")");
    out.push_back(e.as_integer());
  }
  return out;
}

std::vector<std::string> Config::get_strings(std::string_view key) const {
  const auto& v = impl_->value(key);
  if (v.is_string()) return {v.as_string().str};
  if (!v.is_array()) fail(key, "expected an array of strings, got " + type_name(v));
  std::vector<std::string> out;
  for (const auto& e : v.as_array()) {
    if (!e.is_string()) fail(key, "expected an array of strings, found " + type_name(e));
    out.push_back(e.as_string().str);
  }
  return out;
}

namespace {
std::string toml_text(const toml::value& v) {
  std::ostringstream s;
  s << std::setprecision(17) << v;
  return s.str();
}
}  // namespace

std::string Config::get_string(std::string_view key, const std::string& fallback) const {
  check_fallback(key, toml_text(toml::value(fallback)));
  return has(key) ? get_string(key) : fallback;
}
double Config::get_double(std::string_view key, double fallback, Range r) const {
  check_fallback(key, toml_text(toml::value(fallback)));
  return has(key) ? get_double(key, r) : fallback;
}
std::int64_t Config::get_int(std::string_view key, std::int64_t fallback, Range r) const {
  check_fallback(key, toml_text(toml::value(fallback)));
  return has(key) ? get_int(key, r) : fallback;
}
bool Config::get_bool(std::string_view key, bool fallback) const {
  check_fallback(key, fallback ? "true" : "false");
  return has(key) ? get_bool(key) : fallback;
}

std::vector<double> Config::get_double_or_doubles(std::string_view key, Range r) const {
  const auto& v = impl_->value(key);
  if (v.is_array()) return get_doubles(key, r);
  return {get_double(key, r)};
}

std::string Config::get_choice(std::string_view key, const std::vector<std::string>& choices_in,
                               const std::string& fallback) const {
  std::vector<std::string> choices = choices_in;
  if (const Key* k = declared(impl_->table, key)) {
    if (choices.empty()) choices = k->choices;
    if (!k->choices.empty() && choices != k->choices)
      throw std::logic_error(impl_->table->tool() + ": the code's choices of '" + std::string(key) +
                             "' differ from its key table's");
    if (!fallback.empty()) check_fallback(key, toml_text(toml::value(fallback)));
    if (!has(key) && !k->fallback.empty()) return get_string(key);  // the declared default
  }
  if (!has(key)) {
    if (fallback.empty()) (void)get_string(key);  // throws "missing key"
    return fallback;
  }
  const std::string s = get_string(key);
  if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    fail(key, "'" + s + "' is not one of " + list);
  }
  return s;
}

std::vector<std::string> Config::keys(std::string_view table) const {
  std::vector<std::string> out;
  const toml::value* v = find(impl_->root, table);
  if (v && v->is_table())
    for (const auto& [k, child] : v->as_table()) out.push_back(k);
  std::sort(out.begin(), out.end());
  return out;
}

void Config::mark_used(std::string_view key) const { impl_->used.insert(std::string(key)); }

void Config::reject_unknown() const {
  std::vector<std::pair<std::string, const toml::value*>> leaves;
  collect_leaves(impl_->root, "", leaves);
  std::vector<std::pair<std::uint32_t, std::string>> unknown;
  for (const auto& [key, v] : leaves) {
    bool ok = false;
    // A key is used when it, or a table above it, was marked.
    std::string k = key;
    while (true) {
      if (impl_->used.count(k)) {
        ok = true;
        break;
      }
      const auto dot = k.rfind('.');
      if (dot == std::string::npos) break;
      k.resize(dot);
    }
    if (!ok) unknown.emplace_back(v->location().line(), key);
  }
  if (unknown.empty()) return;
  std::sort(unknown.begin(), unknown.end());
  const std::string& key = unknown.front().second;
  fail(key, "unknown key (misspelt, or not used by this tool)");
}

std::string Config::table_toml(std::string_view table) const {
  const toml::value* v = find(impl_->root, table);
  if (v == nullptr || !v->is_table()) fail(table, "expected a table");
  toml::value copy = toml::table(v->as_table().begin(), v->as_table().end());  // without the source's comments
  std::ostringstream s;
  s << std::setprecision(17) << copy;
  return s.str();
}

std::string Config::dump() const {
  std::ostringstream s;
  s << impl_->root;
  return s.str();
}

const std::string& Config::source_name() const { return impl_->source; }

}  // namespace cg
