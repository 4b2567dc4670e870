// cg-md: run LAMMPS from a spec into an H5MD trajectory, or import LAMMPS dumps.
#include <filesystem>
#include <iostream>

#include "app/app_mpi.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/md/import.hpp"
#include "cg/md/keys.hpp"
#include "cg/md/run.hpp"
#include "cg/potential/potential.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app("cg-md",
                   "Run LAMMPS (embedded, MPI-capable) from a spec and store the trajectory as H5MD 1.1.\n"
                   "Without -c a built-in default runs: 256-atom fcc Lennard-Jones crystal at T* = 0.1.",
                   "cg-md -c spec.toml --set run.temperature=0.2 -o traj.h5\n"
                   "  mpirun -np 2 cg-md -c spec.toml -o traj.h5\n"
                   "  cg-md import dump.lammpstrj.gz --data system.data --units metal --pair 'pair_style eam' \\\n"
                   "      --pair 'pair_coeff * * Cu_u3.eam' -o traj.h5");
  app.add_config("run specification (TOML); see docs/tools/cg-md.md");
  app.add_keys(cg::md::spec_keys());
  app.add_list("potentials", "list the supported potential styles and exit", cg::potential::list_styles_text);
  app.add_list("import-keys", "print the configuration keys of `cg-md import` as a Markdown table and exit",
               [] { return cg::md::import_keys().markdown(); });
  app.add_output("traj.h5", "output H5MD trajectory");
  std::string log;
  bool screen = false, print_input = false;
  app.cli().add_option("--log", log, "LAMMPS log file (default: <output stem>.lammps.log beside the output)");
  app.cli().add_flag("--screen", screen, "show LAMMPS' screen output");
  app.cli().add_flag("--print-input", print_input,
                     "write the system as a LAMMPS data file <output stem>.data, print the equivalent plain LAMMPS "
                     "input (no trajectory) and exit");

  cg::md::ImportOptions imp;
  auto* import = app.cli().add_subcommand("import", "convert LAMMPS text dumps (or LAMMPS dump h5md files) to H5MD");
  import->add_option("dumps", imp.dumps, "dump files, in time order (dump custom text, .gz allowed, or H5MD)")
      ->required()
      ->check(CLI::ExistingFile);
  import->add_option("--data", imp.data_file, "LAMMPS data file for the masses (and atom types)")
      ->check(CLI::ExistingFile);
  std::string units, potential_file;
  std::vector<std::string> pair;
  double timestep = 0;
  import->add_option("--units", units, "unit style of the dump: lj, metal, real, si (default lj)");
  import->add_option("--mass", imp.masses, "per-type mass TYPE=MASS (repeatable), instead of --data")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  import->add_option("-o,--output", app.output, "output H5MD trajectory");
  import->add_option("--timestep", timestep, "MD time step, to convert steps to time (default 0)");
  import
      ->add_option("--potential", potential_file,
                   "the potential the dump was made with: a cg::potential TOML table, or a LAMMPS input whose "
                   "pair_style/pair_coeff lines are taken")
      ->check(CLI::ExistingFile);
  import
      ->add_option(
          "--pair", pair,
          "a LAMMPS pair command of the run (repeatable): --pair 'pair_style eam' --pair 'pair_coeff * * Cu_u3.eam'")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  import->footer(cg::md::import_keys().help());
  import->fallthrough();  // -q, -c, --set given after "import" are the main options

  return app.run(
      argc, argv,
      [&]() -> int {
        const fs::path output = fs::absolute(app.output);
        if (*import) {
          // Configuration first (-c / --set: units, timestep, masses, data, potential...), then
          // the options given on the command line.
          cg::Config cfg;
          if (!app.config_path.empty() || !app.sets.empty()) {
            cfg = app.load_config("", &cg::md::import_keys());
            cg::md::apply_import_config(cfg, imp);
          }
          if (import->count("--units")) imp.units = units;
          if (import->count("--timestep")) imp.timestep = timestep;
          if (!potential_file.empty() && !pair.empty())
            throw cg::UsageError("import: give --potential or --pair, not both");
          if (!potential_file.empty()) imp.potential = cg::md::potential_of_file(potential_file);
          if (!pair.empty()) imp.potential = cg::potential::toml_from_lammps(pair, "--pair");
          imp.output = output;
          app.start_mpi();  // only under an MPI launcher
          auto prov = app.provenance(cfg);
          const auto n = cg::md::import_trajectory(imp, prov);
          cg::info("cg-md: imported " + std::to_string(n) + " frames into " + output.string());
          if (imp.potential.empty())
            cg::warn(
                "cg-md import: no potential recorded (--potential or --pair): cg-density will compute no Hardy stress "
                "and cg-body cannot build a body from this trajectory");
          return 0;
        }
        const cg::Config cfg = app.load_config(cg::md::default_md_spec());
        const cg::md::MdSpec spec = cg::md::parse_md_spec(cfg);
        if (print_input) {
          // The same system for a plain `lmp -in` run: the data file goes beside the output.
          const fs::path data = output.parent_path() / (output.stem().string() + ".data");
          if (app.rank == 0) {
            if (spec.input_file.empty()) {
              cg::io::AtomicOutput d(data);
              cg::md::write_system_data(spec, d.temp_path());
              d.commit();
            }
            std::cout << cg::md::plain_lammps_input(spec, data.string());
          }
          return 0;
        }
        app.start_mpi();  // under an MPI launcher; a serial run starts MPI for LAMMPS only in run_md
        cg::md::RunOptions opt;
        opt.output = output;
        opt.log = log;
        opt.screen = screen;
        const auto sum = cg::md::run_md(spec, opt, app.provenance(cfg));
        if (app.rank == 0)
          std::cout << "cg-md: wrote " << sum.frames << " frames of " << sum.natoms << " atoms to " << output.string()
                    << " (mean T " << sum.mean_temperature << "; LAMMPS log " << sum.log.string() << ")\n";
        return 0;
      },
      cg::app::mpi_hooks());
}
