// cg-body: build the statistical peridynamic body (body.h5) from per-atom statistics
// (density.h5) or from one frame of an H5MD trajectory (exact positions, T = 0).
#include <filesystem>
#include <iostream>

#include "app/app.hpp"
#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"

namespace {
// The potential (and its units) may come from the trajectory the statistics were made from.
void check_same_atoms(const cg::body::AtomSet& a, const cg::body::AtomSet& t) {
  if (a.units != t.units)
    throw cg::UsageError("units mismatch: " + a.source + " is in '" + a.units + "' units but " + t.source + " in '" +
                         t.units + "'");
  if (a.natoms() != t.natoms())
    throw cg::UsageError("atom sets differ: " + a.source + " has " + std::to_string(a.natoms()) + " atoms, " + t.source +
                         " " + std::to_string(t.natoms()));
  for (std::size_t k = 0; k < a.natoms(); ++k)
    if (a.species[k] != t.species[k] || a.mass[k] != t.mass[k])
      throw cg::UsageError("atom sets differ: atom " + std::to_string(k) + " has another species or mass in " + t.source +
                           " than in " + a.source);
}
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app("cg-body",
                   "Build the statistically defined peridynamic body of docs/theory.md section 3: nodes at the mean atomic\n"
                   "positions with volumes and masses, a bond to every partner within the horizon (CSR), each bond\n"
                   "carrying the thermally averaged pair micropotential and its linearization (micromodulus tensor).\n"
                   "Input: density.h5 (per-atom mean and covariance) or an H5MD trajectory (one frame, T = 0).\n"
                   "Keys (-c TOML or --set): horizon [L] (default: cutoff + thermal margin; 2 cutoff for EAM),\n"
                   "quadrature (Gauss-Hermite points per dimension, 5), thermal_margin (6 std devs), frame (-1 = last).",
                   "cg-body density.h5 --trajectory traj.h5 --set horizon=2.8 -o body.h5");
  app.add_config();
  app.add_output("body.h5", "output body file");
  std::string input, traj;
  app.cli().add_option("input", input, "density.h5 or traj.h5 (H5MD)")->required();
  app.cli().add_option("--trajectory", traj, "trajectory the statistics came from (potential, units and atoms are checked)");
  return app.run(argc, argv, [&]() -> int {
    const cg::Config cfg = app.load_config();
    cg::body::BodyOptions opt;
    opt.horizon = cfg.get_double("horizon", 0.0, cg::Range::nonnegative());
    opt.quadrature = static_cast<int>(cfg.get_int("quadrature", 5, cg::Range::between(1, 40)));
    opt.thermal_margin = cfg.get_double("thermal_margin", 6.0, cg::Range::nonnegative());
    const long frame = static_cast<long>(cfg.get_int("frame", -1));
    cfg.reject_unknown();

    cg::body::AtomSet atoms = cg::body::read_atom_set(input, frame);
    auto prov = app.provenance(cfg);
    prov.add_input(input);
    if (!traj.empty()) {
      const cg::body::AtomSet t = cg::body::read_atom_set_trajectory(traj, frame);
      check_same_atoms(atoms, t);
      if (atoms.potential.empty()) atoms.potential = t.potential;
      prov.add_input(traj);
    }
    const cg::body::Body b = cg::body::build_body(atoms, opt);
    cg::io::AtomicOutput out(fs::absolute(app.output));
    cg::body::write_body(out.temp_path(), b, prov);
    out.commit();
    cg::info(b.history.back() + " -> " + app.output);
    return 0;
  });
}
