// cg-export: coarse-grained potentials and models of a PD body for other programs: LAMMPS pair
// tables, PD micromodulus tables, LAMMPS PERI decks, LAMMPS bonded networks. Options are parsed
// here; the physics is in libcg/export (docs/tools/cg-export.md).
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app/app.hpp"
#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/export/bonded.hpp"
#include "cg/export/keys.hpp"
#include "cg/export/micromodulus.hpp"
#include "cg/export/output.hpp"
#include "cg/export/pair_table.hpp"
#include "cg/export/peri.hpp"

namespace {

namespace ex = cg::exporter;
const std::vector<std::string> kKinds = {"pair", "micromodulus", "peri", "bonds"};

std::ofstream open(const std::filesystem::path& p) {
  std::ofstream o(p);
  if (!o) throw cg::Error(p.string() + ": cannot write");
  return o;
}

std::string pair(const cg::body::Body& b, const cg::Config& c, ex::OutputSet& out, const std::string& header) {
  ex::PairTableOptions o;
  o.points = static_cast<int>(c.get_int("pair.points", o.points));
  o.inner = c.get_double("pair.inner");
  o.interpolation = c.get_choice("pair.interpolation", {}, o.interpolation);
  o.covariance = c.get_choice("pair.covariance", {}, o.covariance);
  o.tolerance = c.get_double("pair.tolerance", o.tolerance);
  o.quadrature = static_cast<int>(c.get_int("pair.quadrature", o.quadrature));
  c.reject_unknown();
  const ex::PairTables t = ex::pair_tables(b, o);
  {
    const auto& p = out.add("pair.table");
    auto f = open(p);
    ex::write_pair_tables(f, t, header);
    ex::check_written(f, p);
  }
  const auto& p = out.add("pair.in");
  auto f = open(p);
  f << header << "# include in a LAMMPS input after the atoms exist (units " << t.units << ")\n"
    << t.commands("pair.table");
  ex::check_written(f, p);
  std::ostringstream s;
  s << t.tables.size() << " tables of " << t.points << " points, r from " << t.inner << " to " << t.cutoff << "\n"
    << t.commands("pair.table");
  for (const auto& q : t.tables)
    if (q.covariance_deviation > 0)
      s << q.keyword << ": isotropic mean covariance, max |S_b - s^2 I| / s^2 = " << q.covariance_deviation << "\n";
  return s.str();
}

std::string micromodulus(const cg::body::Body& b, const cg::Config& c, ex::OutputSet& out, const std::string& header) {
  const std::string by = c.get_choice("micromodulus.by");
  const double tol = c.get_double("micromodulus.tolerance");
  c.reject_unknown();
  const auto& p = out.add("micromodulus.csv");
  auto f = open(p);
  std::size_t rows = 0;
  if (by == "vector") {
    const auto r = ex::micromodulus_classes(b, tol);
    ex::write_micromodulus_classes(f, b, r, header);
    rows = r.size();
  } else {
    const auto r = ex::micromodulus_shells(b, tol);
    ex::write_micromodulus_shells(f, b, r, header);
    rows = r.size();
  }
  ex::check_written(f, p);
  return std::to_string(rows) + (by == "vector" ? " bond classes" : " shells") + " of " + std::to_string(b.nbonds()) +
         " bond entries\n";
}

std::string peri(const cg::body::Body& b, const cg::Config& c, ex::OutputSet& out, const std::string& header) {
  ex::PeriOptions o;
  o.model = c.get_choice("peri.model", {}, o.model);
  o.fit = c.get_choice("peri.fit", {}, o.fit);
  o.horizon = c.get_double("peri.horizon");
  o.lattice_spacing = c.get_double("peri.lattice_spacing");
  if (c.has("peri.s00")) o.s00 = c.get_double("peri.s00");
  o.alpha = c.get_double("peri.alpha");
  o.dt = c.get_double("peri.dt");
  o.steps = c.get_int("peri.steps", o.steps);
  o.thermo_every = c.get_int("peri.thermo_every");
  c.reject_unknown();
  const ex::PeriFit fit = ex::fit_peri(b, o);
  ex::write_peri(b, o, fit, out, header);
  return fit.text();
}

std::string bonds(const cg::body::Body& b, const cg::Config& c, ex::OutputSet& out, const std::string& header) {
  ex::BondedOptions o;
  o.tolerance = c.get_double("bonds.tolerance", o.tolerance);
  o.length_tolerance = c.get_double("bonds.length_tolerance", o.length_tolerance);
  o.dt = c.get_double("bonds.dt");
  o.steps = c.get_int("bonds.steps", o.steps);
  o.thermo_every = c.get_int("bonds.thermo_every");
  o.dump_every = c.get_int("bonds.dump_every");
  c.reject_unknown();
  const ex::BondedNetwork n = ex::bonded_network(b, o);
  const ex::CentralProjection cp = ex::central_projection(b);
  std::string note;
  std::istringstream cpt(cp.text());
  for (std::string line; std::getline(cpt, line);) note += "# " + line + "\n";
  {
    const auto& p = out.add("bonds.data");
    auto f = open(p);
    ex::write_bonded_data(f, b, n, header + note);
    ex::check_written(f, p);
  }
  const auto& p = out.add("in.bonds");
  auto f = open(p);
  ex::write_bonded_input(f, b, n, o, "bonds.data", header + note);
  ex::check_written(f, p);
  std::ostringstream s;
  s << b.nodes() << " atoms (" << n.mass.size() << " atom types), " << n.bi.size() << " bonds (" << n.K.size()
    << " bond types; merging changed K or masses by at most " << n.type_change << " and r0 by " << n.length_change
    << ", relative)";
  if (n.self_image > 0) s << ", " << n.self_image << " self-image entries skipped";
  if (n.unmirrored > 0) s << ", " << n.unmirrored << " bonds with one entry";
  s << "\nstable time step estimate " << n.stable_dt << "\n" << cp.text();
  return s.str();
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  cg::app::App app(
      "cg-export",
      "Coarse-grained potentials and models of a PD body (body.h5) for other programs, into the folder -o:\n"
      "  pair          LAMMPS pair_style table file (pair.table, pair.in) of the bond micropotentials\n"
      "                (atomistic pair bodies; keys [pair] points, inner, interpolation, covariance, tolerance, "
      "quadrature)\n"
      "  micromodulus  PD micromodulus table micromodulus.csv ([micromodulus] by = vector | length, tolerance)\n"
      "  peri          LAMMPS PERI deck body.data, in.pd with peri/lps or peri/pmb fitted to the bonds' K, G\n"
      "                ([peri] model, fit, horizon, lattice_spacing, s00, alpha, dt, steps, thermo_every)\n"
      "  bonds         LAMMPS bonded network bonds.data, in.bonds (bond_style harmonic; cg-pd's pmb_bond) for\n"
      "                mpirun -np N lmp ([bonds] tolerance, length_tolerance, dt, steps, thermo_every, dump_every)\n"
      "Only the table of the chosen kind is read (the others' keys are accepted and ignored).\n"
      "See docs/tools/cg-export.md.",
      "cg-export bonds body.h5 --set bonds.steps=1000 -o lmp && cd lmp && mpirun -np 4 lmp -in in.bonds\n"
      "  cg-export pair body.h5                  (writes ./pair/pair.table and ./pair/pair.in)\n"
      "  cg-export peri body.h5 --set peri.model=pmb -o peri");
  app.add_config();
  app.add_keys(cg::exporter::config_keys());
  app.cli().add_option("-o,--output", app.output, "output folder, created if missing (default: ./<kind>)");
  std::string kind, input;
  app.cli()
      .add_option("kind", kind, "what to export: pair | micromodulus | peri | bonds")
      ->required()
      ->check(CLI::IsMember(kKinds));
  app.cli()
      .add_option("input", input, "body.h5 (cg-body, cg-homogenize, cg-rescale or hand-made)")
      ->required()
      ->check(CLI::ExistingFile);
  return app.run(argc, argv, [&]() -> int {
    if (app.output.empty()) app.output = kind;
    const cg::Config cfg = app.load_config();
    for (const auto& k : kKinds)
      if (k != kind) cfg.mark_used(k);
    const cg::body::Body b = cg::body::read_body(input);
    auto prov = app.provenance(cfg);
    prov.add_input(input);
    const std::string header = ex::text_header(prov);
    ex::OutputSet out(app.output);
    std::string summary;
    if (kind == "pair")
      summary = pair(b, cfg, out, header);
    else if (kind == "micromodulus")
      summary = micromodulus(b, cfg, out, header);
    else if (kind == "peri")
      summary = peri(b, cfg, out, header);
    else
      summary = bonds(b, cfg, out, header);
    out.commit();
    if (!cg::quiet()) std::cout << summary;
    std::string files;
    for (const auto& p : out.final_paths()) files += " " + p.filename().string();
    cg::info("cg-export " + kind + ": wrote" + files + " to " + fs::path(app.output).string());
    return 0;
  });
}
