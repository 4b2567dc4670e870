#pragma once
// Helpers for the pd tests: programmatic bodies and simulations.
#include <memory>
#include <random>

#include "cg/pd/simulation.hpp"

namespace cg::pd::test {

// Simple-cubic block of nx*ny*nz nodes, spacing a, density rho, volume a^3; node ids 1..N.
inline Body block(int nx, int ny, int nz, double a, double rho, bool periodic, std::string units = "si") {
  Body b;
  b.units = std::move(units);
  b.lattice_spacing = a;
  std::int64_t id = 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        b.id.push_back(id++);
        b.type.push_back(1);
        b.x0.insert(b.x0.end(), {(i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a});
        b.volume.push_back(a * a * a);
        b.density.push_back(rho);
      }
  b.v0.assign(b.x0.size(), 0.0);
  b.no_fail.assign(b.id.size(), 0);
  b.box.lo = {0, 0, 0};
  b.box.len = {nx * a, ny * a, nz * a};
  b.box.periodic = {periodic, periodic, periodic};
  b.source = "test block";
  return b;
}

inline std::unique_ptr<Simulation> simulate(Body b, std::unique_ptr<Model> m, Options o) {
  sort_morton(b);
  return std::make_unique<Simulation>(std::move(b), std::move(m), std::move(o));
}

}  // namespace cg::pd::test
