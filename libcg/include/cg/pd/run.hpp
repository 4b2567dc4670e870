#pragma once
// A cg-pd run from a TOML configuration (keys in docs/tools/cg-pd.md): body, model, integrator,
// loads; outputs an H5MD trajectory of the nodes (per-particle "damage", observables per frame),
// a thermo CSV (step,time,ke,pe,etotal,temperature,pressure,stress xx..yz,broken_bonds,...),
// and checkpoints. Also writes a LAMMPS data file + input deck for the same PMB/LPS problem.
#include <filesystem>
#include <memory>
#include <string>

#include "cg/core/config.hpp"
#include "cg/io/provenance.hpp"
#include "cg/pd/simulation.hpp"
#include "cg/pd/static.hpp"
#include "cg/pd/stress.hpp"

namespace cg::pd {

struct RunPlan {
  std::unique_ptr<Simulation> sim;
  std::int64_t steps = 0;
  std::int64_t thermo_every = 100;
  std::int64_t dump_every = 0;        // 0: first and final frames only
  std::int64_t checkpoint_every = 0;  // 0: only at the end (when a checkpoint path is set)
  std::string thermo_path;            // CSV or empty
  std::string checkpoint_path;        // or empty
  std::string restart_path;           // continue from this checkpoint
  std::vector<std::string> inputs;    // files read (for provenance)
  bool node_stress = false;           // output.stress: nu_I per frame in pd.h5 (/particles/all/stress)
  std::string stress_field_path;      // output.stress_field: nu_psi on a grid per frame (density.h5 layout)
  StressGrid stress_grid;             // its grid over the body's reference box
  std::unique_ptr<density::Kernel> stress_kernel;
  bool stress_grid_normalize = true;
  bool static_solve = false;  // [static]: FIRE to equilibrium instead of run.steps of dynamics
  StaticOptions static_options;
};

// Reads everything, validates, and calls cfg.reject_unknown().
RunPlan plan_from_config(const Config& cfg);
// Runs and writes outputs atomically (no partial files on failure).
void execute(RunPlan& plan, const std::filesystem::path& trajectory, io::Provenance prov);

// LAMMPS deck for the same problem (PMB or LPS): DIR/body.data, DIR/in.pd (nve, indenter).
void export_lammps(const Simulation& sim, std::int64_t steps, std::int64_t thermo_every,
                   const std::filesystem::path& dir);
// Writes a LAMMPS atom_style peri data file of the body in its current state.
void write_lammps_data(const Simulation& sim, const std::filesystem::path& path);

}  // namespace cg::pd
