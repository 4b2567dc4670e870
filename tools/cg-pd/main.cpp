// cg-pd: the peridynamic dynamics engine (PMB, linear, tabulated, LPS; NVE, Langevin, NPH;
// damage, contact, indenter, walls). Options are parsed here; the physics is in libcg/pd.
#include <cstdio>
#include <filesystem>

#include "app/app.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/pd/keys.hpp"
#include "cg/pd/model.hpp"
#include "cg/pd/run.hpp"

int main(int argc, char** argv) {
  cg::app::App app("cg-pd", "Peridynamic dynamics of a PD body (LAMMPS PERI conventions)",
                   "cg-pd rescaled.h5 -o pd.h5                      (a body with the defaults)\n"
                   "  cg-pd rescaled.h5 --set run.steps=5000 --set run.dump_every=10 -o pd.h5\n"
                   "  cg-pd -c run.toml -o pd.h5                       (see docs/tools/cg-pd.md)");
  app.add_config();
  app.add_keys(cg::pd::config_keys());
  app.add_output("pd.h5", "H5MD trajectory of the nodes");
  std::string export_dir, body;
  app.cli().add_option("body", body,
                       "a body.h5 to run (body.source = body_h5, body.file = BODY): with no -c, the defaults run it "
                       "(its own bonds, a fifth of the stable step, 1000 steps, Langevin at the body's temperature)");
  app.add_list("models", "list the registered PD models and exit", [] { return cg::pd::model_registry().list(); });
  app.cli().add_option(
      "--export-lammps", export_dir,
      "write DIR/body.data and DIR/in.pd for the same problem under LAMMPS (mpirun lmp -in in.pd) and exit");
  return app.run(argc, argv, [&] {
    if (app.config_path.empty() && body.empty())
      throw cg::UsageError("give a body.h5 to run, or -c/--config: a run configuration (see --help)");
    cg::Config cfg = app.load_config();
    if (!body.empty()) {
      if (!std::filesystem::exists(body)) throw cg::UsageError(body + ": no such file");
      cfg.apply_override("body.source=\"body_h5\"");
      cfg.apply_override("body.file=\"" + body + "\"");
    }
    cg::pd::RunPlan plan = cg::pd::plan_from_config(cfg);
    if (!export_dir.empty()) {
      cg::pd::export_lammps(*plan.sim, plan.steps, plan.thermo_every, export_dir);
      cg::info("wrote " + export_dir + "/body.data and " + export_dir + "/in.pd");
      return 0;
    }
    cg::pd::execute(plan, app.output, app.provenance(cfg));
    return 0;
  });
}
