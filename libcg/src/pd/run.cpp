#include "cg/pd/run.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/body/body_io.hpp"
#include "cg/io/h5md.hpp"

namespace cg::pd {
namespace {

std::array<double, 3> vec3(const Config& c, const std::string& key) {
  const auto v = c.get_doubles(key);
  if (v.size() != 3) c.fail(key, "expected 3 numbers");
  return {v[0], v[1], v[2]};
}

std::string fmt(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

RunPlan plan_from_config(const Config& cfg) {
  RunPlan plan;
  const std::string src = cfg.get_choice("body.source", {"lammps_data", "body_h5", "lattice"});
  // A body.h5 carries its units (the run's by default); the others are in `units` (default si).
  std::string body_units;
  if (src == "body_h5" && cfg.has("body.file") && std::filesystem::exists(cfg.get_string("body.file")))
    body_units = body::read_body_units(cfg.get_string("body.file"));
  const std::string units = cfg.get_string("units", body_units.empty() ? "si" : body_units);
  if (!is_unit_style(units)) cfg.fail("units", "unknown unit style '" + units + "' (lj, metal, real, si)");
  Body body;
  if (src == "lattice") {
    body = lattice_body(cfg, "body", units);
  } else {
    const std::string file = cfg.get_string("body.file");
    if (!std::filesystem::exists(file)) cfg.fail("body.file", "no such file '" + file + "'");
    plan.inputs.push_back(file);
    if (src == "lammps_data") {
      body = read_lammps_peri_data(file, units);
      body.lattice_spacing = cfg.get_double("body.lattice_spacing", Range::positive());
      const std::string p = cfg.get_string("body.periodic", "");
      for (char ch : p) {
        if (ch < 'x' || ch > 'z') cfg.fail("body.periodic", "expected letters from 'xyz'");
        body.box.periodic[static_cast<std::size_t>(ch - 'x')] = true;
      }
      body::validate(body, file);
    } else {
      body = body::read_body(file);
      if (cfg.has("body.lattice_spacing")) body.lattice_spacing = cfg.get_double("body.lattice_spacing", Range::positive());
      if (body.units != units) cfg.fail("units", "the body is in '" + body.units + "' units, the run in '" + units + "'");
    }
  }
  complete_for_engine(body);
  for (const auto& name : cfg.keys("nofail")) {
    const std::string t = "nofail." + name;
    const auto lo = vec3(cfg, t + ".lo"), hi = vec3(cfg, t + ".hi");
    for (std::size_t i = 0; i < body.nodes(); ++i) {
      bool in = true;
      for (std::size_t d = 0; d < 3; ++d) in = in && body.x[3 * i + d] >= lo[d] && body.x[3 * i + d] <= hi[d];
      if (in) body.no_fail[i] = 1;
    }
  }
  sort_morton(body);
  auto model = make_model(cfg, "model", body);
  Options o;
  // Without run.dt the step is a fifth of the stable estimate (set below, once the bonds exist).
  const bool auto_dt = !cfg.has("run.dt");
  o.dt = auto_dt ? 1.0 : cfg.get_double("run.dt", Range::positive());
  plan.steps = cfg.get_int("run.steps", 1000, Range::nonnegative());
  plan.thermo_every = cfg.get_int("run.thermo_every", 100, Range::at_least(1));
  plan.dump_every = cfg.get_int("run.dump_every", 0, Range::nonnegative());
  plan.checkpoint_every = cfg.get_int("run.checkpoint_every", 0, Range::nonnegative());
  // A body of a temperature is run at it (Langevin) unless an ensemble is named.
  const double body_T = body.temperature;
  o.ensemble = cfg.get_choice("run.ensemble", {"nve", "langevin", "nph", "npt"}, body_T > 0 ? "langevin" : "nve");
  if (o.langevin()) {
    o.temperature = body_T > 0 ? cfg.get_double("run.temperature", body_T, Range::nonnegative())
                               : cfg.get_double("run.temperature", Range::nonnegative());
    o.tau = cfg.has("run.tau") || !auto_dt ? cfg.get_double("run.tau", Range::positive()) : 0.0;  // auto: 100 dt
  }
  if (o.barostat()) {
    o.pressure = cfg.get_double("run.pressure");
    o.piston_mass = cfg.get_double("run.piston_mass", Range::positive());
  }
  o.seed = static_cast<std::uint64_t>(cfg.get_int("run.seed", 1, Range::at_least(0)));
  o.contact = cfg.get_bool("run.contact", true);
  o.contact_skin = cfg.get_double("run.contact_skin", 0.5 * body.lattice_spacing, Range::positive());
  o.extra_dof = static_cast<int>(cfg.get_int("run.extra_dof", 0, Range::nonnegative()));
  if (cfg.has("indenter")) {
    o.indenter.enabled = true;
    o.indenter.center = vec3(cfg, "indenter.center");
    o.indenter.velocity = cfg.has("indenter.velocity") ? vec3(cfg, "indenter.velocity") : std::array<double, 3>{0, 0, 0};
    o.indenter.radius = cfg.get_double("indenter.radius", Range::positive());
    o.indenter.k = cfg.get_double("indenter.k", Range::positive());
  }
  for (const auto& name : cfg.keys("wall")) {
    const std::string t = "wall." + name;
    Wall w;
    const std::string ax = cfg.get_choice(t + ".axis", {"x", "y", "z"});
    w.axis = ax[0] - 'x';
    w.position = cfg.get_double(t + ".position");
    w.side = cfg.get_choice(t + ".side", {"above", "below"}) == "above" ? 1 : -1;
    w.k = cfg.get_double(t + ".k", Range::positive());
    o.walls.push_back(w);
  }
  for (const auto& name : cfg.keys("boundary")) {
    const std::string t = "boundary." + name;
    BoundaryCondition bc;
    bc.name = name;
    const std::string kind = cfg.get_choice(t + ".kind", {"fixed", "velocity", "displacement", "body_force"});
    bc.kind = kind == "fixed"          ? BoundaryCondition::Kind::fixed
              : kind == "velocity"     ? BoundaryCondition::Kind::velocity
              : kind == "displacement" ? BoundaryCondition::Kind::displacement
                                       : BoundaryCondition::Kind::body_force;
    bc.lo = vec3(cfg, t + ".lo");
    bc.hi = vec3(cfg, t + ".hi");
    if (bc.kind != BoundaryCondition::Kind::fixed) bc.value = vec3(cfg, t + ".value");
    if (bc.kind == BoundaryCondition::Kind::displacement) bc.ramp = cfg.get_double(t + ".ramp", 0.0, Range::at_least(0.0));
    o.boundaries.push_back(bc);
  }
  plan.thermo_path = cfg.get_string("output.thermo", "");
  plan.checkpoint_path = cfg.get_string("output.checkpoint", "");
  plan.restart_path = cfg.get_string("run.restart", "");
  std::vector<std::array<std::array<double, 3>, 3>> cracks;
  for (const auto& name : cfg.keys("precrack")) {
    const std::string t = "precrack." + name;
    cracks.push_back({vec3(cfg, t + ".origin"), vec3(cfg, t + ".u"), vec3(cfg, t + ".w")});
  }
  cfg.reject_unknown();
  plan.sim = std::make_unique<Simulation>(std::move(body), std::move(model), o);
  for (const auto& c : cracks) precrack(plan.sim->bonds(), plan.sim->body(), c[0].data(), c[1].data(), c[2].data());
  if (!plan.restart_path.empty()) {
    plan.inputs.push_back(plan.restart_path);
    plan.sim->read_checkpoint(plan.restart_path);
  }
  const double dtc = plan.sim->stable_dt();
  if (auto_dt) {
    plan.sim->set_time_step(0.2 * dtc);
    info("cg-pd: run.dt = " + fmt(0.2 * dtc) + " (default: 0.2 x the stable step estimate)" +
         (o.langevin() && !cfg.has("run.tau") ? ", run.tau = 100 dt" : ""));
  } else if (o.dt > dtc) {
    warn("run.dt = " + fmt(o.dt) + " exceeds the stable step estimate " + fmt(dtc) + " (Silling-Askari)");
  }
  return plan;
}

void execute(RunPlan& plan, const std::filesystem::path& trajectory, io::Provenance prov) {
  Simulation& sim = *plan.sim;
  const Body& b = sim.body();
  const std::size_t n = b.nodes();
  for (const auto& f : plan.inputs) prov.add_input(f);
  // Output order: ascending node id.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto p, auto q) { return b.id[p] < b.id[q]; });
  TrajectoryMeta meta;
  meta.units = b.units;
  meta.dimension = b.dimension;
  meta.timestep = sim.options().dt;
  meta.spec = prov.parameters;
  meta.potential = sim.model().describe();
  for (auto i : order) {
    meta.id.push_back(b.id[i]);
    meta.species.push_back(b.type(i));
    meta.mass.push_back(b.mass[i]);
  }
  io::AtomicOutput out(trajectory);
  std::unique_ptr<io::AtomicOutput> thermo_out, ckpt_out;
  std::ofstream csv;
  if (!plan.thermo_path.empty()) {
    thermo_out = std::make_unique<io::AtomicOutput>(plan.thermo_path);
    csv.open(thermo_out->temp_path());
    csv << "step,time,kinetic_energy,potential_energy,total_energy,temperature,pressure,"
           "stress_xx,stress_yy,stress_zz,stress_xy,stress_xz,stress_yz,broken_bonds,indenter_energy,damage_sum,lammps_ke,barostat_energy";
    for (const auto& bc : sim.options().boundaries) csv << ',' << bc.name << "_fx," << bc.name << "_fy," << bc.name << "_fz";
    csv << '\n';
    csv.precision(17);
  }
  io::H5mdOptions ho;
  ho.creator = "cg-pd";
  ho.extra_observables = {"broken_bonds"};
  ho.extra_particle["damage"] = {1, Dim::none};
  {
    io::H5mdWriter w(out.temp_path(), meta, ho);
    auto frame = [&](const ThermoRow& t) {
      Frame f;
      f.step = sim.step_count();
      f.time = sim.time();
      f.box = sim.box();
      f.x.assign(3 * n, {});
      f.v.assign(3 * n, {});
      f.image.assign(3 * n, {});
      const auto dmg = sim.damage();
      std::vector<double> d(n);
      for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = order[k];
        d[k] = dmg[i];
        for (std::size_t c = 0; c < 3; ++c) {
          double x = sim.x()[3 * i + c];
          int img = 0;
          if (f.box.periodic[c]) {
            img = static_cast<int>(std::floor((x - f.box.lo[c]) / f.box.len[c]));
            x -= img * f.box.len[c];
          }
          f.x[3 * k + c] = x;
          f.v[3 * k + c] = sim.v()[3 * i + c];
          f.image[3 * k + c] = img;
        }
      }
      if (!f.box.periodic[0] || !f.box.periodic[1] || !f.box.periodic[2]) {
        // non-periodic directions: bounding box of the current positions
        for (std::size_t c = 0; c < 3; ++c) {
          if (f.box.periodic[c]) continue;
          double lo = 1e300, hi = -1e300;
          for (std::size_t k = 0; k < n; ++k) { lo = std::min(lo, f.x[3 * k + c]); hi = std::max(hi, f.x[3 * k + c]); }
          f.box.lo[c] = lo;
          f.box.len[c] = std::max(hi - lo, b.lattice_spacing);
        }
      }
      f.has_thermo = true;
      f.thermo.temperature = t.temperature;
      f.thermo.kinetic_energy = t.kinetic;
      f.thermo.potential_energy = t.potential;
      f.thermo.pressure = t.pressure;
      for (std::size_t c = 0; c < 6; ++c) f.thermo.pressure_tensor[c] = -t.stress[c];
      w.append(f, {{"broken_bonds", static_cast<double>(t.broken_bonds)}}, {{"damage", d}});
    };
    auto row = [&](const ThermoRow& t) {
      if (!csv.is_open()) return;
      csv << t.step << ',' << t.time << ',' << t.kinetic << ',' << t.potential << ',' << t.total << ',' << t.temperature
          << ',' << t.pressure;
      for (double s : t.stress) csv << ',' << s;
      csv << ',' << t.broken_bonds << ',' << t.indenter_energy << ',' << t.damage_sum << ',' << t.lammps_ke << ',' << t.barostat_energy;
      for (const auto& g : t.group_force) csv << ',' << g[0] << ',' << g[1] << ',' << g[2];
      csv << '\n';
    };
    if (plan.restart_path.empty()) sim.setup();
    ThermoRow t0 = sim.thermo();
    row(t0);
    frame(t0);
    Progress bar("cg-pd", static_cast<std::size_t>(plan.steps));
    double seconds = 0, cpu_seconds = 0;
    const std::int64_t start = sim.step_count();
    // CPU time over the whole loop (std::clock is a system call, ~1.4 us: not per step).
    const std::clock_t c_loop = std::clock();
    for (std::int64_t s = 1; s <= plan.steps; ++s) {
      const auto t_a = std::chrono::steady_clock::now();
      sim.step();
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_a).count();
      bar.tick();
      const bool last = s == plan.steps;
      const bool th = (sim.step_count() % plan.thermo_every == 0) || last;
      const bool dump = last || (plan.dump_every > 0 && sim.step_count() % plan.dump_every == 0);
      if (th || dump) {
        const ThermoRow t = sim.thermo();
        if (!std::isfinite(t.total)) throw Error("step " + std::to_string(sim.step_count()) + ": the energy is not finite (time step too large?)");
        if (th) row(t);
        if (dump) frame(t);
      }
      if (!plan.checkpoint_path.empty() && plan.checkpoint_every > 0 && sim.step_count() % plan.checkpoint_every == 0 && !last) {
        io::AtomicOutput c(plan.checkpoint_path);
        sim.write_checkpoint(c.temp_path());
        c.commit();
      }
    }
    (void)start;
    cpu_seconds = static_cast<double>(std::clock() - c_loop) / CLOCKS_PER_SEC;
    bar.done();
    {
      // LAMMPS counts directed bonds (i->j and j->i); cg-pd stores and evaluates each bond once.
      const double nnz = static_cast<double>(sim.bonds().directed());
      const double bond_bytes = static_cast<double>(sim.bonds().bytes() + sim.model().bytes());
      std::ostringstream msg;
      msg.precision(4);
      msg << plan.steps << " steps in " << seconds << " s (time stepping only; CPU time of all threads over the loop, output included, " << cpu_seconds << " s): " << (seconds > 0 ? nnz * static_cast<double>(plan.steps) / seconds : 0.0)
          << " directed-bond updates/s; " << n << " nodes, " << nnz << " directed bonds, " << bond_bytes / nnz
          << " bytes per directed bond, " << static_cast<double>(sim.node_bytes()) / static_cast<double>(n) << " bytes per node; " << sim.bonds().size() << " bonds stored once, "
          << bond_bytes / static_cast<double>(sim.bonds().size()) << " bytes per bond (model data included); contact list built "
          << sim.contacts().builds() << " times";
      info(msg.str());
    }
    w.finish(prov);
  }
  if (!plan.checkpoint_path.empty()) {
    ckpt_out = std::make_unique<io::AtomicOutput>(plan.checkpoint_path);
    sim.write_checkpoint(ckpt_out->temp_path());
    {
      const h5::File f = h5::File::open_rw(ckpt_out->temp_path());
      io::write_provenance(f.root(), prov);
    }
  }
  if (csv.is_open()) {
    csv.close();
    if (!csv) throw Error(plan.thermo_path + ": write failed");
  }
  out.commit();
  if (thermo_out) thermo_out->commit();
  if (ckpt_out) ckpt_out->commit();
}

void write_lammps_data(const Simulation& sim, const std::filesystem::path& path) {
  const Body& b = sim.body();
  const std::size_t n = b.nodes();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto p, auto q) { return b.id[p] < b.id[q]; });
  std::ofstream o(path);
  if (!o) throw Error(path.string() + ": cannot write");
  int ntypes = 1;
  for (auto t : b.species) ntypes = std::max(ntypes, static_cast<int>(t));
  o << "LAMMPS data file (atom_style peri) written by cg-pd\n\n" << n << " atoms\n" << ntypes << " atom types\n\n";
  const Box& bx = sim.box();
  for (std::size_t d = 0; d < 3; ++d) {
    double lo = bx.lo[d], hi = bx.lo[d] + bx.len[d];
    if (!bx.periodic[d]) {
      lo = 1e300; hi = -1e300;
      for (std::size_t i = 0; i < n; ++i) { lo = std::min(lo, b.x[3 * i + d]); hi = std::max(hi, b.x[3 * i + d]); }
      lo -= b.lattice_spacing; hi += b.lattice_spacing;
    }
    o << fmt(lo) << ' ' << fmt(hi) << ' ' << "xyz"[d] << "lo " << "xyz"[d] << "hi\n";
  }
  o << "\nAtoms # peri\n\n";
  for (auto i : order)
    o << b.id[i] << ' ' << b.type(i) << ' ' << fmt(b.volume[i]) << ' ' << fmt(b.density(i)) << ' ' << fmt(b.x[3 * i]) << ' '
      << fmt(b.x[3 * i + 1]) << ' ' << fmt(b.x[3 * i + 2]) << '\n';
  o << "\nVelocities\n\n";
  for (auto i : order)
    o << b.id[i] << ' ' << fmt(sim.v()[3 * i]) << ' ' << fmt(sim.v()[3 * i + 1]) << ' ' << fmt(sim.v()[3 * i + 2]) << '\n';
  if (!o) throw Error(path.string() + ": write failed");
}

void export_lammps(const Simulation& sim, std::int64_t steps, std::int64_t thermo_every, const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const auto peri = sim.model().lammps_peri();
  if (!peri)
    throw UsageError("--export-lammps: LAMMPS has no equivalent of model '" + sim.model().name() +
                     "' (pmb, or lps with influence = \"inverse\")");
  auto num = [](double v) { return std::isfinite(v) ? fmt(v) : std::string("1e300"); };
  write_lammps_data(sim, dir / "body.data");
  const Body& b = sim.body();
  const Options& o = sim.options();
  if (o.ensemble != "nve") throw UsageError("--export-lammps: only ensemble 'nve' is exported");
  std::ofstream in(dir / "in.pd");
  in << "# written by cg-pd --export-lammps\n";
  in << "units " << b.units << "\n";
  in << "boundary";
  for (std::size_t d = 0; d < 3; ++d) in << (b.box.periodic[d] ? " p" : " s");
  in << "\natom_style peri\natom_modify map array\n";
  // LAMMPS' lattice scale is the spacing, except in lj units, where it is the reduced density
  // (an sc lattice of density rho* has the spacing (1/rho*)^(1/3)).
  const double lc = b.lattice_spacing;
  in << "lattice sc " << fmt(b.units == "lj" ? 1.0 / (lc * lc * lc) : lc) << "\n";
  in << "read_data body.data\n";
  in << "pair_style " << peri->style << "\npair_coeff * *";
  for (const double v : peri->coeffs) in << ' ' << num(v);
  in << "\n";
  in << "neighbor " << fmt(b.lattice_spacing) << " bin\n";
  in << "fix 1 all nve\n";
  if (o.indenter.enabled) {
    const auto& id = o.indenter;
    std::string ce[3];
    for (int d = 0; d < 3; ++d) {
      const auto du = static_cast<std::size_t>(d);
      if (id.velocity[du] != 0) {
        in << "variable c" << "xyz"[d] << " equal \"" << fmt(id.center[du]) << " + step*dt*(" << fmt(id.velocity[du]) << ")\"\n";
        ce[d] = std::string("v_c") + "xyz"[d];
      } else ce[d] = fmt(id.center[du]);
    }
    in << "fix 2 all indent " << fmt(id.k) << " sphere " << ce[0] << ' ' << ce[1] << ' ' << ce[2] << ' ' << fmt(id.radius) << " units box\n";
  }
  in << "compute dmg all damage/atom\ncompute ke all ke\n";
  in << "timestep " << fmt(o.dt) << "\n";
  in << "thermo_style custom step c_ke pe etotal\nthermo_modify format float %.17g\n";
  in << "thermo " << thermo_every << "\n";
  in << "dump 1 all custom " << std::max<std::int64_t>(steps, 1) << " dump.pd id x y z vx vy vz fx fy fz c_dmg\n";
  in << "dump_modify 1 format float %.17g sort id\n";
  in << "run " << steps << "\n";
  if (!in) throw Error((dir / "in.pd").string() + ": write failed");
}

}  // namespace cg::pd
