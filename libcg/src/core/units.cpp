#include "cg/core/units.hpp"

#include <array>

#include "cg/core/error.hpp"

namespace cg {
namespace {

struct Strings {
  const char* length;
  const char* time;
  const char* energy;
  const char* mass;
  const char* velocity;
  const char* force;
  const char* pressure;
  const char* temperature;
};

const Strings& strings_for(const std::string& name) {
  static const Strings metal{"Angstrom", "ps", "eV", "g mol-1", "Angstrom ps-1", "eV Angstrom-1", "bar", "K"};
  static const Strings real{"Angstrom", "fs", "kcal mol-1", "g mol-1", "Angstrom fs-1", "kcal mol-1 Angstrom-1",
                            "atm",      "K"};
  static const Strings si{"m", "s", "J", "kg", "m s-1", "N", "Pa", "K"};
  if (name == "metal") return metal;
  if (name == "real") return real;
  return si;
}

}  // namespace

std::string UnitSystem::unit(Dim d) const {
  if (is_lj() || d == Dim::none) return "";
  const Strings& s = strings_for(name);
  const std::string L = s.length;
  switch (d) {
    case Dim::length:
      return L;
    case Dim::time:
      return s.time;
    case Dim::energy:
      return s.energy;
    case Dim::mass:
      return s.mass;
    case Dim::velocity:
      return s.velocity;
    case Dim::force:
      return s.force;
    case Dim::pressure:
      return s.pressure;
    case Dim::temperature:
      return s.temperature;
    case Dim::mass_density:
      return std::string(s.mass) + " " + L + "-3";
    case Dim::number_density:
      return L + "-3";
    case Dim::momentum_density:
      return std::string(s.mass) + " " + s.velocity + " " + L + "-3";
    case Dim::energy_density:
      return std::string(s.energy) + " " + L + "-3";
    case Dim::inverse_length:
      return L + "-1";
    case Dim::angular_frequency:
      return std::string(s.time) + "-1";
    case Dim::volume:
      return L + "3";
    case Dim::area:
      return L + "2";
    case Dim::none:
      break;
  }
  return "";
}

const UnitSystem& units(std::string_view style) {
  static const std::array<UnitSystem, 4> all{{
      {"lj", 1.0, 1.0, 1.0, 1.0, 0.005},
      {"metal", 8.617343e-5, 1.0364269e-4, 1.0 / 1.0364269e-4, 1.6021765e6, 0.001},
      {"real", 0.0019872067, 48.88821291 * 48.88821291, 1.0 / 48.88821291 / 48.88821291, 68568.415, 1.0},
      {"si", 1.3806504e-23, 1.0, 1.0, 1.0, 1.0e-8},
  }};
  for (const auto& u : all)
    if (u.name == style) return u;
  throw UsageError("unknown unit style '" + std::string(style) + "' (expected one of lj, metal, real, si)");
}

bool is_unit_style(std::string_view style) {
  return style == "lj" || style == "metal" || style == "real" || style == "si";
}

}  // namespace cg
