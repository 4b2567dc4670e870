// Fuzz target: LAMMPS `dump custom` text files (cg::io::DumpReader, what cg-md import reads).
// A frame that is accepted must hold what the reader promises: ids ascending and unique,
// species >= 1, positions (and velocities) finite, positive finite box lengths, one image flag
// triple per atom.
#include <cmath>

#include "cg/io/lammps_dump.hpp"
#include "fuzz_support.hpp"

using cg::fuzz::finding;

namespace {
void check(const cg::io::DumpFrame& df) {
  const auto& f = df.frame;
  const std::size_t n = df.id.size();
  if (n == 0 || df.species.size() != n || f.x.size() != 3 * n || f.image.size() != 3 * n ||
      (!f.v.empty() && f.v.size() != 3 * n))
    finding("accepted frame with inconsistent array sizes");
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0 && df.id[k] <= df.id[k - 1]) finding("accepted frame with unsorted or repeated ids");
    if (df.species[k] < 1) finding("accepted frame with a type < 1");
  }
  for (double x : f.x)
    if (!std::isfinite(x)) finding("accepted frame with a non-finite position");
  for (double v : f.v)
    if (!std::isfinite(v)) finding("accepted frame with a non-finite velocity");
  for (int d = 0; d < 3; ++d)
    if (!(f.box.len[d] > 0) || !std::isfinite(f.box.len[d]) || !std::isfinite(f.box.lo[d]))
      finding("accepted frame with a bad box");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const cg::fuzz::MemFile file(data, size);
  cg::fuzz::guarded([&] {
    cg::io::DumpReader r(file.path());
    while (auto df = r.next()) check(*df);
  });
  return 0;
}
