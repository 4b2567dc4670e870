#pragma once
// Helpers for the pd tests: programmatic bodies and simulations.
#include <algorithm>
#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "cg/pd/simulation.hpp"

namespace cg::pd::test {

// Simple-cubic block of nx*ny*nz nodes, spacing a, density rho, volume a^3; node ids 1..N.
inline Body block(int nx, int ny, int nz, double a, double rho, bool periodic, std::string units = "si") {
  Body b;
  b.units = std::move(units);
  b.kind = "lattice";
  b.lattice_spacing = a;
  std::int64_t id = 1;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        b.id.push_back(id++);
        b.species.push_back(1);
        b.x.insert(b.x.end(), {(i + 0.5) * a, (j + 0.5) * a, (k + 0.5) * a});
        b.volume.push_back(a * a * a);
        b.mass.push_back(rho * a * a * a);
      }
  b.velocity.assign(b.x.size(), 0.0);
  b.no_fail.assign(b.id.size(), 0);
  b.box.lo = {0, 0, 0};
  b.box.len = {nx * a, ny * a, nz * a};
  b.box.periodic = {periodic, periodic, periodic};
  b.source = "test block";
  return b;
}

// Gives a body directed CSR bonds (offsets, partners, vectors xi), f0 = 0 and C = I.
inline void set_bonds(Body& b, std::vector<std::int64_t> offsets, std::vector<std::int32_t> partners,
                      std::vector<double> xi) {
  const std::size_t nnz = partners.size();
  b.offsets = std::move(offsets);
  b.partner = std::move(partners);
  b.zeta = std::move(xi);
  b.f0.assign(3 * nnz, 0.0);
  b.C.assign(9 * nnz, 0.0);
  for (std::size_t k = 0; k < nnz; ++k) b.C[9 * k] = b.C[9 * k + 4] = b.C[9 * k + 8] = 1.0;
  b.family_of_bond.assign(nnz, -1);
}

// Largest |-(U(x + h e_k) - U(x - h e_k)) / (2h) - F[k]| over the coordinates `coords`, U the
// engine's potential energy (thermo) and F the node forces (3N, force density x volume) at x.
inline double gradient_error(Simulation& sim, const std::vector<double>& F, const std::vector<std::size_t>& coords,
                             double h) {
  double err = 0;
  for (const std::size_t k : coords) {
    const double x0 = sim.x()[k];
    sim.x()[k] = x0 + h;
    const double Up = sim.thermo().potential;
    sim.x()[k] = x0 - h;
    const double Um = sim.thermo().potential;
    sim.x()[k] = x0;
    err = std::max(err, std::abs(-(Up - Um) / (2 * h) - F[k]));
  }
  return err;
}

// Every `stride`-th coordinate of n nodes (0, stride, 2 stride, ... < 3n).
inline std::vector<std::size_t> every(std::size_t stride, std::size_t n) {
  std::vector<std::size_t> k;
  for (std::size_t c = 0; c < 3 * n; c += stride) k.push_back(c);
  return k;
}

inline std::unique_ptr<Simulation> simulate(Body b, std::unique_ptr<Model> m, Options o) {
  sort_morton(b);
  return std::make_unique<Simulation>(std::move(b), std::move(m), std::move(o));
}

}  // namespace cg::pd::test
