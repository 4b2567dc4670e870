#pragma once
// The one registry idiom of the library: a named, described list of factories (potential styles,
// density kernels, weighting functions, PD models). Adding one is adding an entry; --list-* prints
// list(); an unknown name is a UsageError listing the known ones.
#include <algorithm>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "cg/core/error.hpp"

namespace cg {

template <class Factory>
struct Registered {
  std::string name;
  std::string summary;  // one line: its keys and what it is
  Factory make;
};

template <class Factory>
class Registry {
 public:
  using Entry = Registered<Factory>;
  // `what` names an entry in messages ("potential style", "kernel", ...).
  Registry(std::string what, std::vector<Entry> entries) : what_(std::move(what)), entries_(std::move(entries)) {}

  const Entry* find(std::string_view name) const {
    for (const auto& e : entries_)
      if (e.name == name) return &e;
    return nullptr;
  }
  // The entry of `name`; UsageError "unknown <what> 'name' (known: a, b, ...)".
  const Entry& at(std::string_view name) const {
    if (const Entry* e = find(name)) return *e;
    throw UsageError("unknown " + what_ + " '" + std::string(name) + "' (known: " + known() + ")");
  }
  std::vector<std::string> names() const {
    std::vector<std::string> n;
    for (const auto& e : entries_) n.push_back(e.name);
    return n;
  }
  std::string known() const {
    std::string s;
    for (const auto& e : entries_) s += (s.empty() ? "" : ", ") + e.name;
    return s;
  }
  // One line per entry: the name padded to a column, then the summary (--list-*).
  std::string list() const {
    std::size_t w = 0;
    for (const auto& e : entries_) w = std::max(w, e.name.size());
    std::string s;
    for (const auto& e : entries_) s += e.name + std::string(w + 2 - e.name.size(), ' ') + e.summary + "\n";
    return s;
  }
  const std::string& what() const { return what_; }
  auto begin() const { return entries_.begin(); }
  auto end() const { return entries_.end(); }
  std::size_t size() const { return entries_.size(); }

 private:
  std::string what_;
  std::vector<Entry> entries_;
};

}  // namespace cg
