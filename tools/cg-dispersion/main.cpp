// cg-dispersion: dispersion curves of crystals (lattice dynamics, MD fluctuations, spectral
// energy density) and of PD bodies and PD runs along a Brillouin-zone path, and their comparison.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/app.hpp"
#include "cg-dispersion/plot_script.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/dispersion/keys.hpp"
#include "cg/dispersion/output.hpp"
#include "cg/dispersion/run.hpp"
#include "cg/io/atomic_file.hpp"

namespace {
namespace fs = std::filesystem;

std::string python() {
  if (const char* p = std::getenv("CG_PYTHON")) return p;
  return fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
}

std::string quoted(const fs::path& p) {
  std::string s = "'";
  for (char c : p.string()) s += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return s + "'";
}

// Runs the plot script on the (temporary) HDF5 table; throws with matplotlib's last error line.
void draw_figure(const fs::path& h5, const fs::path& png, const std::string& shown_name) {
  const fs::path err = fs::temp_directory_path() / ("cg-dispersion-" + std::to_string(::getpid()) + ".plot.stderr");
  const std::string cmd = python() + " - " + quoted(h5) + " " + quoted(png) + " 2> " + quoted(err);
  FILE* pipe = ::popen(cmd.c_str(), "w");
  if (!pipe) throw cg::Error(shown_name + ": cannot start " + python());
  std::fputs(cg_dispersion_tool::plot_script(), pipe);
  const int st = ::pclose(pipe);
  std::string last, line;
  {
    std::ifstream in(err);
    while (std::getline(in, line))
      if (!line.empty()) last = line;
  }
  std::error_code ec;
  fs::remove(err, ec);
  if (st != 0 || !fs::exists(png) || fs::file_size(png) == 0)
    throw cg::Error(shown_name + ": the figure failed (" + python() + " with matplotlib and h5py): " +
                    (last.empty() ? "exit status " + std::to_string(WEXITSTATUS(st)) : last) +
                    " (use --no-figure to skip it)");
}

fs::path with_suffix(const fs::path& csv, const std::string& suffix) {
  return csv.parent_path() / (csv.stem().string() + suffix);
}
}  // namespace

int main(int argc, char** argv) {
  cg::app::App app(
      "cg-dispersion",
      "Dispersion curves omega(k) along a Brillouin-zone path from every source named in the configuration:\n"
      "lattice dynamics of a cg-md crystal (analytic force constants of cg::potential, or central finite\n"
      "displacements through LAMMPS), the fluctuation method and the spectral energy density (SED, Lorentzian\n"
      "fits) of a cg-md or cg-pd trajectory, the linearized bonds of any body.h5 (Bloch analysis over its\n"
      "period), the closed forms of 1D (constant, PMB, Gaussian) and 3D PMB micromoduli, and a PD lattice as\n"
      "cg-pd builds it. Writes the CSV table (-o), the same in HDF5, phonopy's band.yaml per source and a PNG\n"
      "figure; with [compare] a table of relative errors per band is printed and stored.\n"
      "Sources: one [source.NAME] table each, with kind = lattice_dynamics | fluctuation | sed | body |\n"
      "closed_form | pd_lattice and the keys of that kind (below).",
      "cg-dispersion traj.h5 body.h5 homogenized.h5 rescaled.h5 pd.h5 -o dispersion.csv\n"
      "  cg-dispersion -c dispersion.toml -o out/dispersion.csv   # + out/dispersion.h5, .<source>.band.yaml, .png");
  app.add_config();
  app.add_keys(cg::dispersion::config_keys());
  app.add_output("dispersion.csv", "CSV table (source,path,k,branch,omega,...)");
  std::string h5, figure, yaml_prefix;
  bool no_figure = false, no_yaml = false, print_script = false;
  std::vector<std::string> inputs;
  app.cli().add_option(
      "inputs", inputs,
      "cg-md traj.h5 (lattice dynamics of its crystal + its fluctuations), cg-pd pd.h5, body.h5 files: "
      "sources named after them, compared with the crystal's lattice dynamics");
  app.cli().add_option("--h5", h5, "HDF5 table (default: the CSV name with .h5)");
  app.cli().add_option("--figure", figure, "PNG figure (default: the CSV name with .png)");
  app.cli().add_flag("--no-figure", no_figure, "do not draw the figure (no Python needed)");
  app.cli().add_option("--band-yaml", yaml_prefix,
                       "prefix of the phonopy band.yaml files (default: the CSV name without .csv)");
  app.cli().add_flag("--no-band-yaml", no_yaml, "do not write band.yaml files");
  app.cli().add_flag("--plot-script", print_script, "print the figure's Python script and exit");
  return app.run(argc, argv, [&]() -> int {
    if (print_script) {
      std::cout << cg_dispersion_tool::plot_script();
      return 0;
    }
    if (app.config_path.empty() && inputs.empty())
      throw cg::UsageError(
          "give trajectories and bodies to compare, or -c/--config (a [path] and [source.NAME] tables); see --help");
    // Serial: MPI starts only if LAMMPS is needed (finite displacements), on one rank.
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
      if (const char* n = std::getenv(v); n && std::atoi(n) > 1)
        throw cg::UsageError("cg-dispersion is serial; do not start it under mpirun (" + std::string(v) + "=" + n +
                             ")");
    cg::Config cfg = app.load_config();
    for (const auto& kv : cg::dispersion::sources_for_files(inputs, cfg)) cfg.apply_override(kv);
    const fs::path csv = fs::absolute(app.output);
    const fs::path h5p = h5.empty() ? with_suffix(csv, ".h5") : fs::absolute(h5);
    const fs::path png = figure.empty() ? with_suffix(csv, ".png") : fs::absolute(figure);
    const std::string yprefix =
        yaml_prefix.empty() ? (csv.parent_path() / csv.stem()).string() : fs::absolute(yaml_prefix).string();
    if (!fs::is_directory(csv.parent_path()))
      throw cg::UsageError("-o: no such folder '" + csv.parent_path().string() + "'");

    const auto res = cg::dispersion::run_dispersion(cfg);
    auto prov = app.provenance(cfg);
    for (const auto& f : res.inputs) prov.add_input(f);
    const cg::dispersion::Comparison* cmp = res.comparison ? &*res.comparison : nullptr;

    std::vector<std::unique_ptr<cg::io::AtomicOutput>> outs;
    auto open = [&](const fs::path& p) -> const fs::path& {
      outs.push_back(std::make_unique<cg::io::AtomicOutput>(p));
      return outs.back()->temp_path();
    };
    cg::dispersion::write_csv(open(csv), res.curves, res.path);
    const fs::path h5tmp = open(h5p);
    cg::dispersion::write_h5(h5tmp, res.curves, res.path, cmp, prov);
    if (!no_yaml)
      for (const auto& c : res.curves)
        cg::dispersion::write_band_yaml(open(yprefix + "." + c.name + ".band.yaml"), c, res.path);
    if (!no_figure) draw_figure(h5tmp, open(png), png.string());
    for (auto& o : outs) o->commit();
    if (cmp) std::cout << cmp->table();
    cg::info("cg-dispersion: " + std::to_string(res.curves.size()) + " source(s) -> " + csv.string() + ", " +
             h5p.string() + (no_yaml ? "" : ", " + yprefix + ".<source>.band.yaml") +
             (no_figure ? "" : ", " + png.string()));
    return 0;
  });
}
