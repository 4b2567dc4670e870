#include "cg/core/config_keys.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace cg {
namespace {

bool matches(const std::vector<std::string>& pattern, const std::vector<std::string>& key) {
  if (pattern.size() != key.size()) return false;
  for (std::size_t i = 0; i < key.size(); ++i)
    if (pattern[i] != "*" && pattern[i] != key[i]) return false;
  return true;
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

std::string joined(const std::vector<std::string>& v, const char* sep) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : sep) + s;
  return out;
}

// "[unit] allowed values" of a key, for comments and tables.
std::string allowed(const Key& k) {
  if (k.type == KeyType::choice) return "one of " + joined(k.choices, ", ");
  return range_description(k.range);
}

std::string default_text(const Key& k) {
  if (!k.fallback.empty()) return k.note.empty() ? k.fallback : k.fallback + " (" + k.note + ")";
  return k.note.empty() ? "none" : k.note;
}

bool has_wildcard(const std::string& name) { return name.find('*') != std::string::npos; }

std::string md_escape(std::string s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

}  // namespace

// One definition of a dotted key's components, for the key tables and Config's TOML lookups.
std::vector<std::string> key_components(std::string_view key) {
  std::vector<std::string> out(1);
  for (char c : key) {
    if (c == '.')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

bool Range::bounded() const { return std::isfinite(lo) || std::isfinite(hi); }

std::string key_type_name(KeyType t) {
  switch (t) {
    case KeyType::string:
      return "string";
    case KeyType::choice:
      return "choice";
    case KeyType::real:
      return "real";
    case KeyType::integer:
      return "integer";
    case KeyType::boolean:
      return "boolean";
    case KeyType::reals:
      return "reals";
    case KeyType::integers:
      return "integers";
    case KeyType::strings:
      return "strings";
    case KeyType::real_or_reals:
      return "real(s)";
    case KeyType::table:
      return "table";
  }
  return "?";
}

std::string range_description(const Range& r) {
  const bool lo = std::isfinite(r.lo), hi = std::isfinite(r.hi);
  if (lo && hi) return "in [" + num(r.lo) + ", " + num(r.hi) + "]";
  if (lo) return std::string(r.lo_open ? "> " : ">= ") + num(r.lo);
  if (hi) return "<= " + num(r.hi);
  return "";
}

KeyTable::KeyTable(std::string tool, std::vector<Key> keys) : tool_(std::move(tool)), keys_(std::move(keys)) {
  for (std::size_t i = 0; i < keys_.size(); ++i) {
    const Key& k = keys_[i];
    for (std::size_t j = 0; j < i; ++j)
      if (keys_[j].name == k.name) throw std::logic_error(tool_ + " key table: '" + k.name + "' declared twice");
    if (k.type == KeyType::choice && !k.fallback.empty() &&
        std::find(k.choices.begin(), k.choices.end(), k.fallback.substr(1, k.fallback.size() - 2)) == k.choices.end())
      throw std::logic_error(tool_ + " key table: the default of '" + k.name + "' is not one of its choices");
  }
}

const Key* KeyTable::find(std::string_view name) const {
  std::vector<std::string> key = key_components(name);
  for (const Key& k : keys_)
    if (matches(key_components(k.name), key)) return &k;
  // A key inside a declared table (checked by the code that reads that table).
  while (key.size() > 1) {
    key.pop_back();
    for (const Key& k : keys_)
      if (k.type == KeyType::table && matches(key_components(k.name), key)) return &k;
  }
  return nullptr;
}

std::string KeyTable::help() const {
  std::ostringstream s;
  s << "Configuration keys (-c FILE.toml or --set key=value; --print-config prints them as TOML, "
       "--print-keys as a table):\n";
  for (const Key& k : keys_) {
    s << "  " << k.name << " (" << key_type_name(k.type);
    if (!k.unit.empty()) s << ", " << k.unit;
    s << "; default " << default_text(k) << ")";
    const std::string a = allowed(k);
    if (!a.empty()) s << " " << a;
    s << ": " << k.help << "\n";
  }
  return s.str();
}

std::string KeyTable::print_config() const {
  // Top-level keys first (TOML puts them before any table header), then each table in the order
  // its first key is declared.
  std::vector<std::string> tables{""};
  std::map<std::string, std::vector<const Key*>> by_table;
  for (const Key& k : keys_) {
    const auto dot = k.name.rfind('.');
    const std::string t = dot == std::string::npos ? "" : k.name.substr(0, dot);
    if (!by_table.count(t) && !t.empty()) tables.push_back(t);
    by_table[t].push_back(&k);
  }
  std::ostringstream s;
  s << "# " << tool_ << " configuration: every key with its default (a commented key has no fixed default)\n";
  for (const auto& t : tables) {
    if (!by_table.count(t)) continue;
    const bool wild = has_wildcard(t);
    if (!t.empty()) s << "\n" << (wild ? "# [" : "[") << t << "]\n";
    for (const Key* k : by_table[t]) {
      const std::string leaf = t.empty() ? k->name : k->name.substr(t.size() + 1);
      std::string comment = "# " + key_type_name(k->type);
      if (!k->unit.empty()) comment += " [" + k->unit + "]";
      const std::string a = allowed(*k);
      if (!a.empty()) comment += ", " + a;
      comment += ": " + k->help;
      if (k->type == KeyType::table) {
        s << "# [" << k->name << "]  " << comment << "\n";
      } else if (!k->fallback.empty() && !wild && !has_wildcard(leaf)) {
        s << leaf << " = " << k->fallback << "  " << comment << (k->note.empty() ? "" : " (" + k->note + ")") << "\n";
      } else {
        s << "# " << leaf << " = <" << (k->note.empty() ? "no default" : k->note) << ">  " << comment << "\n";
      }
    }
  }
  return s.str();
}

std::string KeyTable::markdown() const {
  std::ostringstream s;
  s << "| key | type | default | unit | allowed | description |\n|---|---|---|---|---|---|\n";
  for (const Key& k : keys_)
    s << "| `" << k.name << "` | " << key_type_name(k.type) << " | " << md_escape(default_text(k)) << " | "
      << md_escape(k.unit) << " | " << md_escape(allowed(k)) << " | " << md_escape(k.help) << " |\n";
  return s.str();
}

}  // namespace cg
