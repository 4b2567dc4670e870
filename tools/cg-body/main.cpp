// cg-body: build the statistical peridynamic body (body.h5) from per-atom statistics
// (density.h5) or from one frame of an H5MD trajectory (exact positions, T = 0).
#include <filesystem>
#include <iostream>

#include "app/app.hpp"
#include "cg/body/body.hpp"
#include "cg/body/body_io.hpp"
#include "cg/body/keys.hpp"
#include "cg/body/state.hpp"
#include "cg/body/tdep.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"

namespace {
// The potential (and its units) may come from the trajectory the statistics were made from.
void check_same_atoms(const cg::body::AtomSet& a, const cg::body::AtomSet& t) {
  if (a.units != t.units)
    throw cg::UsageError("units mismatch: " + a.source + " is in '" + a.units + "' units but " + t.source + " in '" +
                         t.units + "'");
  if (a.natoms() != t.natoms())
    throw cg::UsageError("atom sets differ: " + a.source + " has " + std::to_string(a.natoms()) + " atoms, " +
                         t.source + " " + std::to_string(t.natoms()));
  for (std::size_t k = 0; k < a.natoms(); ++k)
    if (a.species[k] != t.species[k] || a.mass[k] != t.mass[k])
      throw cg::UsageError("atom sets differ: atom " + std::to_string(k) + " has another species or mass in " +
                           t.source + " than in " + a.source);
}

bool is_h5md(const std::string& path) {
  if (!std::filesystem::exists(path) || !cg::h5::is_hdf5(path)) return false;
  return cg::h5::File::open_read(path).root().exists("h5md");
}

// model = "auto": tdep when a 3D trajectory of T > 0 with at least `min_frames` frames is at hand.
std::string resolve_model(const std::string& model, const std::string& traj, long first) {
  if (model != "auto") return model;
  if (traj.empty()) return "statistical";
  cg::io::H5mdReader r(traj);
  const long n = static_cast<long>(r.frames());
  const long used = first < 0 ? -first : n - first;
  if (r.meta().dimension != 3 || used < 10) return "statistical";
  return cg::body::trajectory_temperature(traj, first) > 0 ? "tdep" : "statistical";
}

cg::body::Body tdep_body(const std::string& traj, const cg::body::TdepOptions& topt, long first, bool state_term,
                         cg::body::ForceSamples& s, cg::body::TdepFit& fit) {
  s = cg::body::read_force_samples(traj, first);
  fit = cg::body::fit_force_constants(s, topt);
  cg::body::Body b = cg::body::build_tdep_body(s.atoms, fit, s.atoms.temperature);
  if (state_term) {
    if (s.stress_source == "none")
      cg::warn(traj + ": no pressure tensor and no potential: the state term takes the reference stress as 0");
    cg::body::add_state_term(b, s.stress);
  }
  return b;
}
}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app(
      "cg-body",
      "Build the statistically defined peridynamic body of docs/theory.md section 3: nodes at the mean atomic\n"
      "positions with volumes and masses, a bond to every partner within the horizon (CSR), each bond\n"
      "carrying the thermally averaged pair micropotential and its linearization (micromodulus tensor).\n"
      "Input: density.h5 (per-atom mean and covariance) or an H5MD trajectory (one frame, T = 0; or, with\n"
      "model tdep, the force constants fitted to its frames).",
      "cg-body density.h5 --trajectory traj.h5 --set horizon=2.8 -o body.h5");
  app.add_config();
  app.add_keys(cg::body::config_keys());
  app.add_output("body.h5", "output body file");
  std::string input, traj;
  app.cli().add_option("input", input, "density.h5 or traj.h5 (H5MD)")->required();
  app.cli().add_option("--trajectory", traj,
                       "trajectory the statistics came from (potential, units and atoms are checked)");
  return app.run(argc, argv, [&]() -> int {
    const cg::Config cfg = app.load_config();
    cg::body::BodyOptions opt;
    opt.horizon = cfg.get_double("horizon");
    opt.quadrature = static_cast<int>(cfg.get_int("quadrature"));
    opt.thermal_margin = cfg.get_double("thermal_margin");
    opt.state_term = cfg.get_bool("state_term");
    const long frame = static_cast<long>(cfg.get_int("frame"));
    const std::string model = cfg.get_choice("model");
    cg::body::TdepOptions topt;
    topt.cutoff = cfg.get_double("tdep.cutoff");
    topt.tolerance = cfg.get_double("tdep.tolerance");
    const long first = static_cast<long>(cfg.get_int("tdep.first_frame"));
    cfg.reject_unknown();
    const std::string traj_of = is_h5md(input) ? input : traj;
    // An explicit `frame` asks for that frame's exact positions: auto keeps the statistical model.
    const std::string used = cfg.has("frame") && model == "auto" ? "statistical" : resolve_model(model, traj_of, first);
    if (used == "tdep" && traj_of.empty())
      throw cg::UsageError("model tdep: needs the trajectory (an H5MD input or --trajectory traj.h5)");
    if (used == "tdep") {
      auto prov = app.provenance(cfg);
      if (input != traj_of) prov.add_input(input);  // statistics given with --trajectory: recorded, not used
      prov.add_input(traj_of);
      cg::body::ForceSamples s;
      cg::body::TdepFit fit;
      const cg::body::Body b = tdep_body(traj_of, topt, first, opt.state_term, s, fit);
      cg::io::AtomicOutput out(fs::absolute(app.output));
      cg::body::write_body(out.temp_path(), b, prov);
      cg::body::write_force_constants(out.temp_path(), fit, s);
      out.commit();
      cg::info(b.history.back() + " -> " + app.output);
      return 0;
    }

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
