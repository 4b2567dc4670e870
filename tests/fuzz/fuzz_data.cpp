// Fuzz target: LAMMPS data files, both readers of them: the Masses section (cg-md import --data,
// cg::io::read_data_masses) and atom_style peri bodies (cg-pd body.source = "lammps_data",
// cg::pd::read_lammps_peri_data followed by the body check cg-pd applies). Accepted masses are
// positive and finite; an accepted body passes cg::body::validate or is refused by it with a
// cg::Error.
#include <cmath>

#include "cg/body/body.hpp"
#include "cg/io/lammps_dump.hpp"
#include "cg/pd/body.hpp"
#include "fuzz_support.hpp"

using cg::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const cg::fuzz::MemFile file(data, size);
  cg::fuzz::guarded([&] {
    const auto info = cg::io::read_data_masses(file.path());
    for (const auto& [t, m] : info.masses)
      if (t < 1 || !(m > 0) || !std::isfinite(m))
        finding("accepted a mass that is not positive and finite, or a type < 1");
  });
  cg::fuzz::guarded([&] {
    cg::body::Body b = cg::pd::read_lammps_peri_data(file.path(), "si");
    b.lattice_spacing = 1.0;
    cg::body::validate(b, file.path());
    for (double x : b.x)
      if (!std::isfinite(x)) finding("validated a body with a non-finite position");
    cg::pd::sort_morton(b);  // what cg-pd does next
  });
  return 0;
}
