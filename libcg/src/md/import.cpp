#include "cg/md/import.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/lammps_dump.hpp"
#include "cg/md/keys.hpp"
#include "cg/potential/potential.hpp"

namespace cg::md {

namespace {

std::map<int, double> mass_table(const ImportOptions& opt) {
  std::map<int, double> m;
  if (!opt.data_file.empty()) m = io::read_data_masses(opt.data_file).masses;
  for (const auto& s : opt.masses) {
    const auto eq = s.find('=');
    const std::string ts = eq == std::string::npos ? "" : s.substr(0, eq),
                      ms = eq == std::string::npos ? "" : s.substr(eq + 1);
    char* tend = nullptr;
    char* mend = nullptr;
    const long t = std::strtol(ts.c_str(), &tend, 10);
    const double v = std::strtod(ms.c_str(), &mend);
    if (ts.empty() || ms.empty() || *tend != '\0' || *mend != '\0' || t < 1 || !(v > 0) || !std::isfinite(v))
      throw UsageError("--mass '" + s + "': expected TYPE=MASS with TYPE >= 1 and a finite MASS > 0");
    m[static_cast<int>(t)] = v;
  }
  return m;
}

std::vector<double> masses_for(const std::map<int, double>& table, const std::vector<std::int32_t>& species,
                               const std::string& where) {
  std::vector<double> out;
  out.reserve(species.size());
  for (auto t : species) {
    auto it = table.find(t);
    if (it == table.end())
      throw UsageError(where + ": no mass for atom type " + std::to_string(t) + " (give --data FILE or --mass " +
                       std::to_string(t) + "=M)");
    out.push_back(it->second);
  }
  return out;
}

}  // namespace

std::string potential_of_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw UsageError(path + ": no such file");
  const auto lines = potential::pair_commands_of_file(path);
  bool lammps = false;
  for (const auto& l : lines) lammps = lammps || !l.empty();
  if (lammps) return potential::toml_from_lammps(lines, path);
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  potential::make_potential_from_toml(text.str(), path);  // validates
  return text.str();
}

void apply_import_config(const Config& cfg, ImportOptions& opt) {
  cfg.ensure_bound(import_keys());
  opt.units = cfg.get_choice("units", {}, opt.units);
  opt.timestep = cfg.get_double("timestep", opt.timestep);
  if (cfg.has("data")) opt.data_file = cfg.get_string("data");
  if (cfg.has("masses")) {
    const auto m = cfg.get_doubles("masses");
    for (std::size_t t = 0; t < m.size(); ++t) {
      if (!(m[t] > 0) || !std::isfinite(m[t])) cfg.fail("masses", "must be positive and finite");
      opt.masses.push_back(std::to_string(t + 1) + "=" + std::to_string(m[t]));
    }
  }
  const int given = (cfg.has("potential") ? 1 : 0) + (cfg.has("potential_file") ? 1 : 0) + (cfg.has("pair") ? 1 : 0);
  if (given > 1) cfg.fail("potential", "give one of potential, potential_file, pair");
  if (cfg.has("potential")) {
    auto p = potential::make_potential(cfg, "potential.");  // validates and marks the keys read
    (void)p;
    opt.potential = cfg.table_toml("potential");
  } else if (cfg.has("potential_file")) {
    opt.potential = potential_of_file(cfg.get_string("potential_file"));
  } else if (cfg.has("pair")) {
    opt.potential = potential::toml_from_lammps(cfg.get_strings("pair"), cfg.where("pair"));
  }
  cfg.reject_unknown();
}

std::size_t import_trajectory(const ImportOptions& opt, io::Provenance prov) {
  if (opt.dumps.empty()) throw UsageError("import: no dump files given");
  (void)units(opt.units);  // validates
  if (!opt.potential.empty()) potential::make_potential_from_toml(opt.potential, "import: potential");
  if (!(opt.timestep >= 0) || !std::isfinite(opt.timestep))
    throw UsageError("--timestep must be finite and >= 0 (got " + format_value(opt.timestep) + ")");
  const auto table = mass_table(opt);
  io::AtomicOutput out(opt.output);
  std::unique_ptr<io::H5mdWriter> writer;
  TrajectoryMeta meta;
  std::size_t frames = 0;
  std::int64_t last_step = -1;

  auto start = [&](const std::vector<std::int64_t>& id, const std::vector<std::int32_t>& species, bool has_v,
                   bool has_f, const std::string& where) {
    meta.units = opt.units;
    meta.timestep = opt.timestep;
    meta.id = id;
    meta.species = species;
    meta.mass = masses_for(table, species, where);
    meta.spec = "# imported by cg-md import from:\n";
    for (const auto& d : opt.dumps) meta.spec += "# " + d + "\n";
    meta.potential = opt.potential;
    io::H5mdOptions ho;
    ho.creator = "cg-md import";
    ho.velocities = has_v;
    ho.forces = has_f;  // fx fy fz in the dump (or /force in an H5MD input): stored for cg-body's tdep model
    ho.thermo = false;
    writer = std::make_unique<io::H5mdWriter>(out.temp_path(), meta, ho);
  };
  auto put = [&](Frame& f, const std::vector<std::int64_t>& id, const std::string& where) {
    if (id != meta.id)
      throw Error(where + ": step " + std::to_string(f.step) + ": the set of atom ids differs from the first frame");
    if (f.step <= last_step && frames > 0)
      throw Error(where + ": step " + std::to_string(f.step) + " does not follow step " + std::to_string(last_step));
    last_step = f.step;
    f.time = static_cast<double>(f.step) * opt.timestep;
    writer->append(f);
    ++frames;
  };

  for (const auto& path : opt.dumps) {
    prov.add_input(path);
    if (h5::is_hdf5(path)) {
      io::H5mdReader r(path);
      for (std::size_t i = 0; i < r.frames(); ++i) {
        Frame f = r.frame(i);
        if (!writer) start(r.meta().id, r.meta().species, r.has_velocity(), r.has_force(), path);
        if (f.image.empty()) f.image.assign(f.x.size(), 0);
        if (writer && f.v.empty() && r.has_velocity()) throw Error(path + ": frame without velocities");
        put(f, r.meta().id, path);
      }
    } else {
      io::DumpReader r(path);
      while (auto df = r.next()) {
        if (!writer) start(df->id, df->species, !df->frame.v.empty(), !df->frame.f.empty(), path);
        put(df->frame, df->id, path);
      }
    }
  }
  if (!writer || frames == 0) throw Error(opt.dumps.front() + ": no frames found");
  writer->finish(prov);
  writer.reset();
  out.commit();
  return frames;
}

}  // namespace cg::md
