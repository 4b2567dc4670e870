// Uses the installed libcg: prints k_B in metal units and the library version.
#include <cstdio>

#include "cg/core/units.hpp"
#include "cg/io/provenance.hpp"

int main() {
  std::printf("boltz=%.7e version=%s\n", cg::units("metal").boltz, cg::io::cg_version().c_str());
  return cg::units("metal").boltz == 8.617343e-5 ? 0 : 1;
}
