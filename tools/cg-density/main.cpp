// cg-density: per-atom statistics and Hardy fields (density, momentum, energy, stress,
// temperature) of an H5MD trajectory, optionally with conformance to a reference trajectory.
#include <filesystem>
#include <iostream>

#include "app/app_mpi.hpp"
#include "cg/core/error.hpp"
#include "cg/density/kernel.hpp"
#include "cg/density/keys.hpp"
#include "cg/density/run.hpp"
#include "cg/potential/potential.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app("cg-density",
                   "Per-atom position statistics and Hardy localization fields of an H5MD trajectory -> density.h5.\n"
                   "Layout of the output: docs/schemas/density.md.",
                   "cg-density traj.h5 --set kernel.type=quartic_sphere --set kernel.radius=6.0 -o density.h5\n"
                   "  mpirun -np 2 cg-density traj.h5 -c density.toml -o density.h5");
  app.add_config("density configuration (TOML); see docs/tools/cg-density.md");
  app.add_output("density.h5", "output density.h5");
  std::string input, reference;
  app.cli().add_option("trajectory", input, "input H5MD trajectory (traj.h5)")->check(CLI::ExistingFile);
  app.cli()
      .add_option("--reference", reference, "reference trajectory of the same atoms (conformance)")
      ->check(CLI::ExistingFile);
  app.add_keys(cg::density::config_keys());
  app.add_list("kernels", "list the localization kernels and exit", cg::density::list_kernels_text);
  app.add_list("potentials", "list the supported potential styles and exit", cg::potential::list_styles_text);
  return app.run(
      argc, argv,
      [&]() -> int {
        if (input.empty()) throw cg::UsageError("missing the input trajectory (see --help)");
        cg::Config cfg = app.load_config();
        if (!reference.empty())
          cfg.apply_override("conformance.reference=\"" + fs::absolute(reference).string() + "\"");
        app.start_mpi();  // only under an MPI launcher: a serial run never starts MPI
        const auto s =
            cg::density::run_density(fs::absolute(input), cfg, fs::absolute(app.output), app.provenance(cfg));
        if (app.rank == 0)
          std::cout << "cg-density: " << s.frames << " frames of " << s.natoms << " atoms, " << s.points << " points, "
                    << s.atom_stamps << " atom stamps, " << s.bond_points << " bond-point evaluations in " << s.seconds
                    << " s (stamping " << s.field_seconds << " s) -> " << fs::absolute(app.output).string() << "\n";
        return 0;
      },
      cg::app::mpi_hooks());
}
