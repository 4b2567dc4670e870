// Steady-state kernel throughput of cg::density::FieldComputer on frame 0 of a trajectory:
// atom-kernel stamps/s (density only, and all channels) and bond-point evaluations/s (Hardy
// stress), best of 5 repetitions after a warm-up (the first call pays the page faults of the
// grid buffers). Each repetition clears the point-major accumulators and calls
// FieldComputer::accumulate (binning, neighbour list and forces included), as cg-density does per frame.
// Build: cmake --build build/release --target stamp_rate
// Run: OMP_NUM_THREADS=2 build/release/benchmarks/stamp_rate traj.h5 [R_density=1.0] [R_stress=2.0]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "cg/density/fields.hpp"
#include "cg/density/statistics.hpp"
#include "cg/io/h5md.hpp"
#include "cg/potential/potential.hpp"

using namespace cg;

static double best(const density::FieldComputer& fc, const density::FrameInput& in, bool bonds) {
  std::vector<double> out;
  double rate = 0;
  for (int it = 0; it < 6; ++it) {
    density::Counters c;
    const auto t0 = std::chrono::steady_clock::now();
    std::fill(out.begin(), out.end(), 0.0);  // what cg-density does per frame (unless density only)
    fc.accumulate(in, out, &c);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (it > 0) rate = std::max(rate, (bonds ? c.bond_points : c.atom_stamps) / dt);
  }
  return rate;
}

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  const double Rd = argc > 2 ? std::atof(argv[2]) : 1.0, Rs = argc > 3 ? std::atof(argv[3]) : 2.0;
  io::H5mdReader rd(argv[1]);
  const Frame f = rd.frame(0);
  const auto x = density::unwrapped_positions(f);
  const auto& u = cg::units(rd.meta().units);
  density::Sampling g63;
  g63.shape = {63, 63, 63};
  density::FieldComputer dens(density::Kernel(density::KernelType::quartic_sphere, Rd), g63, nullptr, u);
  density::FrameInput none{&f.box, &x, nullptr, &rd.meta().mass, &rd.meta().species};
  density::FrameInput withv{&f.box, &x, &f.v, &rd.meta().mass, &rd.meta().species};
  std::printf("atoms %zu, threads %s\n", rd.meta().natoms(),
              std::getenv("OMP_NUM_THREADS") ? std::getenv("OMP_NUM_THREADS") : "default");
  std::printf("atom stamps/s, quartic R=%g, 63^3 grid, mass+number     : %.3g\n", Rd, best(dens, none, false));
  std::printf("atom stamps/s, quartic R=%g, 63^3 grid, all 12 channels : %.3g\n", Rd, best(dens, withv, false));
  {
    const double h = f.box.len[0] / 63 / 2;
    density::FieldComputer hist(
        density::Kernel(density::KernelType::cell, 0, {h, f.box.len[1] / 126, f.box.len[2] / 126}), g63, nullptr, u);
    std::printf("atom stamps/s, histogram (cell kernel = grid cell), 63^3, mass+number: %.3g\n",
                best(hist, none, false));
  }
  auto pot = potential::make_potential_from_toml(rd.meta().potential, "traj");
  density::Sampling g32;
  g32.shape = {32, 32, 32};
  density::FieldComputer st(density::Kernel(density::KernelType::quartic_sphere, Rs), g32, pot.get(), u);
  std::printf("bond-point evals/s, quartic R=%g, 32^3 grid (incl. neighbours, forces, atom stamps): %.3g\n", Rs,
              best(st, withv, true));
}
