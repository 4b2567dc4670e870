#pragma once
// LAMMPS unit styles (lj, metal, real, si) as the toolchain carries them.
// Constants are LAMMPS' own (src/update.cpp, 29 Sep 2021):
//   boltz  : k_B in energy/temperature
//   mvv2e  : mass*velocity^2 -> energy
//   ftm2v  : force/mass*time -> velocity (1/mvv2e)
//   nktv2p : energy/volume -> pressure (also N k_B T / V -> pressure)
// The unit strings follow H5MD (space-separated factors with integer powers); lj has none.
#include <string>
#include <string_view>

namespace cg {

enum class Dim {
  none,
  length,
  time,
  energy,
  mass,
  velocity,
  force,
  pressure,
  temperature,
  mass_density,
  number_density,
  momentum_density,
  energy_density,
  inverse_length,
  angular_frequency,
  volume,
  area
};

struct UnitSystem {
  std::string name;  // lj, metal, real, si
  double boltz = 1.0;
  double mvv2e = 1.0;
  double ftm2v = 1.0;
  double nktv2p = 1.0;
  double default_dt = 0.005;

  // The H5MD `unit` attribute for a quantity of dimension d ("" for lj or dimensionless).
  std::string unit(Dim d) const;
  bool is_lj() const { return name == "lj"; }
};

// Throws cg::UsageError for an unknown style.
const UnitSystem& units(std::string_view style);
bool is_unit_style(std::string_view style);

}  // namespace cg
