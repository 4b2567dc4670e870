#include "cg/pd/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "cg/body/body_io.hpp"
#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/atomic_file.hpp"
#include "cg/io/h5md.hpp"
#include "cg/io/hdf5.hpp"
#include "cg/io/provenance.hpp"
#include "cg/pd/keys.hpp"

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

// output.stress, output.stress_field and [stress_field] (docs/tools/cg-pd.md).
void read_stress_output(const Config& cfg, const Body& body, RunPlan& plan) {
  plan.node_stress = cfg.get_bool("output.stress");
  plan.stress_field_path = cfg.get_string("output.stress_field", "");
  if (plan.stress_field_path.empty()) {
    if (cfg.has("stress_field")) cfg.fail("stress_field", "needs output.stress_field (the file to write)");
    return;
  }
  if (body.dimension != 3)
    cfg.fail("output.stress_field",
             "the stress field needs a 3D body (this one is " + std::to_string(body.dimension) + "D)");
  if (body.box.triclinic()) cfg.fail("output.stress_field", "the stress field needs an orthogonal box");
  StressGrid& g = plan.stress_grid;
  g.box = body.box;
  const double lc = body.lattice_spacing;
  if (cfg.has("stress_field.grid")) {
    const auto v = cfg.get_ints("stress_field.grid");
    if (v.size() != 3) cfg.fail("stress_field.grid", "expected [nx, ny, nz]");
    for (std::size_t d = 0; d < 3; ++d) g.shape[d] = static_cast<int>(v[d]);
  } else {
    for (std::size_t d = 0; d < 3; ++d) g.shape[d] = std::max(1, static_cast<int>(std::lround(g.box.len[d] / lc)));
  }
  plan.stress_grid_normalize = cfg.get_choice("stress_field.normalize") == "grid";
  plan.stress_kernel =
      std::make_unique<density::Kernel>(density::Kernel::from_config(cfg, "stress_field.kernel.", g.box.len, lc));
  plan.stress_kernel->check_fits(g.box.h(), g.box.periodic, "stress_field.kernel");
}

void read_static(const Config& cfg, RunPlan& plan) {
  if (!cfg.has("static")) return;
  plan.static_solve = true;
  StaticOptions& o = plan.static_options;
  const std::string solver = cfg.get_choice("static.solver");
  (void)solver;
  o.force_tolerance = cfg.get_double("static.force_tolerance");
  o.relative_tolerance = cfg.get_double("static.relative_tolerance");
  o.max_iterations = cfg.get_int("static.max_iterations");
  o.dt_max_factor = cfg.get_double("static.dt_max_factor");
}

// [initial_displacement]: x = x0 + amplitude sin(wavevector . x0 + phase) on every node.
struct Wave {
  bool on = false;
  std::array<double, 3> a{}, k{};
  double phase = 0;
};
Wave read_wave(const Config& cfg) {
  Wave w;
  if (!cfg.has("initial_displacement")) return w;
  w.on = true;
  w.a = vec3(cfg, "initial_displacement.amplitude");
  w.k = vec3(cfg, "initial_displacement.wavevector");
  w.phase = cfg.get_double("initial_displacement.phase");
  return w;
}
void apply_wave(const Wave& w, Simulation& sim) {
  const auto& x0 = sim.body().x;
  auto& x = sim.x();
  for (std::size_t i = 0; i < sim.size(); ++i) {
    if (sim.node_groups()[i] != 0) continue;  // boundary groups keep their prescribed positions
    const double arg = w.k[0] * x0[3 * i] + w.k[1] * x0[3 * i + 1] + w.k[2] * x0[3 * i + 2] + w.phase;
    for (std::size_t d = 0; d < 3; ++d) x[3 * i + d] = x0[3 * i + d] + w.a[d] * std::sin(arg);
  }
}

}  // namespace

namespace {

// [body]: the body from a LAMMPS PERI data file, a body.h5 or a lattice, with [nofail] boxes,
// completed for the engine and in Morton order.
Body read_run_body(const Config& cfg, RunPlan& plan) {
  const std::string src = cfg.get_choice("body.source");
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
      body.lattice_spacing = cfg.get_double("body.lattice_spacing");
      const std::string p = cfg.get_string("body.periodic", "");
      for (char ch : p) {
        if (ch < 'x' || ch > 'z') cfg.fail("body.periodic", "expected letters from 'xyz'");
        body.box.periodic[static_cast<std::size_t>(ch - 'x')] = true;
      }
      body::validate(body, file);
    } else {
      body = body::read_body(file);
      if (cfg.has("body.lattice_spacing")) body.lattice_spacing = cfg.get_double("body.lattice_spacing");
      if (body.units != units)
        cfg.fail("units", "the body is in '" + body.units + "' units, the run in '" + units + "'");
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
  return body;
}

// [run] (without run.dt's default, set once the bonds exist) and the steps of the plan.
Options read_run(const Config& cfg, const Body& body, RunPlan& plan) {
  Options o;
  const bool auto_dt = !cfg.has("run.dt");
  o.dt = auto_dt ? 1.0 : cfg.get_double("run.dt");
  plan.steps = cfg.get_int("run.steps");
  plan.thermo_every = cfg.get_int("run.thermo_every");
  plan.dump_every = cfg.get_int("run.dump_every");
  plan.checkpoint_every = cfg.get_int("run.checkpoint_every");
  // A body of a temperature is run at it (Langevin) unless an ensemble is named.
  const double body_T = body.temperature;
  o.ensemble = cfg.get_choice("run.ensemble", {}, body_T > 0 ? "langevin" : "nve");
  if (o.langevin()) {
    o.temperature = body_T > 0 ? cfg.get_double("run.temperature", body_T) : cfg.get_double("run.temperature");
    o.tau = cfg.has("run.tau") || !auto_dt ? cfg.get_double("run.tau") : 0.0;  // auto: 100 dt
  }
  if (o.barostat()) {
    o.pressure = cfg.get_double("run.pressure");
    o.piston_mass = cfg.get_double("run.piston_mass");
  }
  o.seed = static_cast<std::uint64_t>(cfg.get_int("run.seed"));
  o.contact = cfg.get_bool("run.contact");
  o.contact_skin = cfg.get_double("run.contact_skin", 0.5 * body.lattice_spacing);
  o.extra_dof = static_cast<int>(cfg.get_int("run.extra_dof"));
  plan.thermo_path = cfg.get_string("output.thermo", "");
  plan.checkpoint_path = cfg.get_string("output.checkpoint", "");
  plan.restart_path = cfg.get_string("run.restart", "");
  return o;
}

// [indenter], [wall.*], [boundary.*].
void read_loads(const Config& cfg, Options& o) {
  if (cfg.has("indenter")) {
    o.indenter.enabled = true;
    o.indenter.center = vec3(cfg, "indenter.center");
    o.indenter.velocity =
        cfg.has("indenter.velocity") ? vec3(cfg, "indenter.velocity") : std::array<double, 3>{0, 0, 0};
    o.indenter.radius = cfg.get_double("indenter.radius");
    o.indenter.k = cfg.get_double("indenter.k");
  }
  for (const auto& name : cfg.keys("wall")) {
    const std::string t = "wall." + name;
    Wall w;
    w.axis = cfg.get_choice(t + ".axis")[0] - 'x';
    w.position = cfg.get_double(t + ".position");
    w.side = cfg.get_choice(t + ".side") == "above" ? 1 : -1;
    w.k = cfg.get_double(t + ".k");
    o.walls.push_back(w);
  }
  for (const auto& name : cfg.keys("boundary")) {
    const std::string t = "boundary." + name;
    BoundaryCondition bc;
    bc.name = name;
    const std::string kind = cfg.get_choice(t + ".kind");
    bc.kind = kind == "fixed"          ? BoundaryCondition::Kind::fixed
              : kind == "velocity"     ? BoundaryCondition::Kind::velocity
              : kind == "displacement" ? BoundaryCondition::Kind::displacement
                                       : BoundaryCondition::Kind::body_force;
    bc.lo = vec3(cfg, t + ".lo");
    bc.hi = vec3(cfg, t + ".hi");
    if (bc.kind != BoundaryCondition::Kind::fixed) bc.value = vec3(cfg, t + ".value");
    if (bc.kind == BoundaryCondition::Kind::displacement) bc.ramp = cfg.get_double(t + ".ramp");
    o.boundaries.push_back(bc);
  }
}

// The simulation's start: precracks, the initial displacement, a restart, the default time step.
void start(const Config& cfg, RunPlan& plan, const Options& o, bool auto_dt,
           const std::vector<std::array<std::array<double, 3>, 3>>& cracks, const Wave& wave) {
  if (plan.static_solve) check_static(*plan.sim);
  if (wave.on) apply_wave(wave, *plan.sim);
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
}

}  // namespace

RunPlan plan_from_config(const Config& cfg) {
  cfg.ensure_bound(config_keys());
  RunPlan plan;
  Body body = read_run_body(cfg, plan);
  auto model = make_model(cfg, "model", body);
  Options o = read_run(cfg, body, plan);
  read_loads(cfg, o);
  std::vector<std::array<std::array<double, 3>, 3>> cracks;
  for (const auto& name : cfg.keys("precrack")) {
    const std::string t = "precrack." + name;
    cracks.push_back({vec3(cfg, t + ".origin"), vec3(cfg, t + ".u"), vec3(cfg, t + ".w")});
  }
  read_stress_output(cfg, body, plan);
  read_static(cfg, plan);
  const Wave wave = read_wave(cfg);
  cfg.reject_unknown();
  plan.sim = std::make_unique<Simulation>(std::move(body), std::move(model), o);
  start(cfg, plan, o, !cfg.has("run.dt"), cracks, wave);
  return plan;
}

namespace {

// The PD stress field frames of a run, written in the layout of density.h5 (docs/schemas/pd.md).
struct StressFieldFrames {
  std::vector<std::int64_t> step;
  std::vector<double> time;
  std::vector<std::vector<double>> piola;  // per frame: 9 per point, pressure units
  void add(const RunPlan& plan) {
    const Simulation& sim = *plan.sim;
    const PairForces pf = sim.pair_forces();
    std::vector<double> f = stress_field_grid(pf, sim.body().x.data(), sim.body().volume.data(), plan.stress_grid,
                                              *plan.stress_kernel, plan.stress_grid_normalize);
    for (double& v : f) v *= sim.units().nktv2p;
    step.push_back(sim.step_count());
    time.push_back(sim.time());
    piola.push_back(std::move(f));
  }
};

std::vector<double> sym_fields(const std::vector<double>& p9) {
  const std::size_t P = p9.size() / 9;
  std::vector<double> s(6 * P);
  for (std::size_t q = 0; q < P; ++q) {
    const auto a = sym6(&p9[9 * q]);
    std::copy(a.begin(), a.end(), s.begin() + static_cast<std::ptrdiff_t>(6 * q));
  }
  return s;
}

void write_stress_field(const RunPlan& plan, const StressFieldFrames& fr, const std::filesystem::path& path,
                        const io::Provenance& prov) {
  const Simulation& sim = *plan.sim;
  const UnitSystem& u = sim.units();
  const StressGrid& g = plan.stress_grid;
  const auto f = h5::File::create(path);
  const h5::Group& root = f.root();
  root.set_attr("schema_version", static_cast<std::int64_t>(1));
  root.set_attr("creator", std::string("cg-pd"));
  root.set_attr("units", sim.body().units);
  const auto par = root.create("parameters");
  par.write_string("units", sim.body().units);
  par.write_string("kernel", plan.stress_kernel->describe());
  par.write_string("normalization", plan.stress_grid_normalize ? "grid" : "analytic");
  par.write_string("potential", sim.model().describe());
  par.write_string(
      "field",
      "peridynamic stress nu (Lehoucq-Silling force flux) of the model's bond forces, reference configuration");
  par.write_scalar<std::int64_t>("dimension", sim.body().dimension);
  const auto bx = root.create("box");
  bx.write("edges", std::vector<double>{g.box.len[0], 0, 0, 0, g.box.len[1], 0, 0, 0, g.box.len[2]}, {3, 3},
           u.unit(Dim::length));
  bx.write("offset", std::vector<double>(g.box.lo.begin(), g.box.lo.end()), {3}, u.unit(Dim::length));
  bx.write("periodic", std::vector<std::uint8_t>{g.box.periodic[0], g.box.periodic[1], g.box.periodic[2]}, {3});
  const auto gr = root.create("grid");
  gr.write("shape", std::vector<std::int32_t>{g.shape[0], g.shape[1], g.shape[2]}, {3});
  gr.set_attr("layout",
              std::string("fractional cell centres ((i+1/2)/nx, (j+1/2)/ny, (k+1/2)/nz) of the box, i slowest"));
  std::vector<double> pts(3 * g.size());
  for (std::size_t q = 0; q < g.size(); ++q) {
    const auto x = g.point(q);
    std::copy(x.begin(), x.end(), pts.begin() + static_cast<std::ptrdiff_t>(3 * q));
  }
  // [frames,] nx, ny, nz, c (built in order: GCC 12 flags an insert at the front with
  // -Wnull-dereference)
  auto dims = [&](hsize_t c, bool frames) {
    std::vector<hsize_t> d;
    d.reserve(5);
    if (frames) d.push_back(static_cast<hsize_t>(fr.piola.size()));
    for (int s : g.shape) d.push_back(static_cast<hsize_t>(s));
    d.push_back(c);
    return d;
  };
  gr.write("points", pts, dims(3, false), u.unit(Dim::length));
  const auto fl = root.create("fields");
  fl.write("stress", sym_fields(fr.piola.back()), dims(6, false), u.unit(Dim::pressure));
  fl.write("stress_piola", fr.piola.back(), dims(9, false), u.unit(Dim::pressure));
  const auto fg = root.create("frames/fields");
  std::vector<double> all6, all9;
  for (const auto& p : fr.piola) {
    const auto s6 = sym_fields(p);
    all6.insert(all6.end(), s6.begin(), s6.end());
    all9.insert(all9.end(), p.begin(), p.end());
  }
  fg.write("stress", all6, dims(6, true), u.unit(Dim::pressure));
  fg.write("stress_piola", all9, dims(9, true), u.unit(Dim::pressure));
  const auto fo = root.open("frames");
  fo.write("step", fr.step);
  fo.write("time", fr.time, {static_cast<hsize_t>(fr.time.size())}, u.unit(Dim::time));
  io::write_provenance(root, prov);
}

// [static]: FIRE to equilibrium, then the final thermo row and frame.
template <class Row, class FrameFn>
void solve_static(RunPlan& plan, const Row& row, const FrameFn& frame) {
  Simulation& sim = *plan.sim;
  const StaticResult r = minimize_fire(sim, plan.static_options);
  std::ostringstream msg;
  msg.precision(4);
  msg << "cg-pd: static (FIRE): " << r.iterations << " iterations, largest free-node force density " << r.max_force
      << " (tolerance " << r.tolerance << ")";
  if (!r.converged)
    throw Error(msg.str() +
                ": not converged within static.max_iterations = " + std::to_string(plan.static_options.max_iterations));
  info(msg.str());
  const ThermoRow t = sim.thermo();
  if (!std::isfinite(t.total)) throw Error("static: the energy at the minimum is not finite");
  row(t);
  frame(t);
}

// Node stress in output order (9 per node).
std::vector<double> ordered_node_stress(const Simulation& sim, const std::vector<std::size_t>& order) {
  const std::vector<double> s = sim.node_stress();
  std::vector<double> o(9 * order.size());
  for (std::size_t k = 0; k < order.size(); ++k)
    std::copy(s.begin() + static_cast<std::ptrdiff_t>(9 * order[k]),
              s.begin() + static_cast<std::ptrdiff_t>(9 * order[k] + 9),
              o.begin() + static_cast<std::ptrdiff_t>(9 * k));
  return o;
}

}  // namespace

namespace {

// Output order: ascending node id.
std::vector<std::size_t> output_order(const Body& b) {
  const std::size_t n = b.nodes();
  std::vector<std::size_t> order(n);
  // N consecutive ids, each once (LAMMPS' 1 .. N, the usual case): each node's place is its id.
  if (n > 0) {
    const auto [lo, hi] = std::minmax_element(b.id.begin(), b.id.end());
    if (static_cast<std::uint64_t>(*hi - *lo) == n - 1) {
      std::vector<std::uint8_t> seen(n, 0);
      bool once = true;
      for (std::size_t p = 0; p < n && once; ++p) {
        const auto k = static_cast<std::size_t>(b.id[p] - *lo);
        once = seen[k] == 0;
        seen[k] = 1;
        order[k] = p;
      }
      if (once) return order;
    }
  }
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto p, auto q) { return b.id[p] < b.id[q]; });
  return order;
}

TrajectoryMeta trajectory_meta(const Simulation& sim, const io::Provenance& prov,
                               const std::vector<std::size_t>& order) {
  const Body& b = sim.body();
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
  return meta;
}

io::H5mdOptions trajectory_options(const RunPlan& plan) {
  io::H5mdOptions ho;
  ho.creator = "cg-pd";
  ho.extra_observables = {"broken_bonds"};
  ho.extra_particle["damage"] = {1, Dim::none};
  if (plan.node_stress) ho.extra_particle["stress"] = {9, Dim::pressure};
  return ho;
}

// The thermo CSV (output.thermo), written to its atomic file's temporary path.
class ThermoCsv {
 public:
  ThermoCsv(const std::string& path, const Options& opt) {
    if (path.empty()) return;
    path_ = path;
    out_ = std::make_unique<io::AtomicOutput>(path);
    csv_.open(out_->temp_path());
    csv_ << "step,time,kinetic_energy,potential_energy,total_energy,temperature,pressure,"
            "stress_xx,stress_yy,stress_zz,stress_xy,stress_xz,stress_yz,broken_bonds,indenter_energy,damage_sum,"
            "lammps_ke,barostat_energy,indenter_fx,indenter_fy,indenter_fz";
    for (const auto& bc : opt.boundaries) csv_ << ',' << bc.name << "_fx," << bc.name << "_fy," << bc.name << "_fz";
    csv_ << '\n';
    csv_.precision(17);
  }
  void row(const ThermoRow& t) {
    if (!csv_.is_open()) return;
    csv_ << t.step << ',' << t.time << ',' << t.kinetic << ',' << t.potential << ',' << t.total << ',' << t.temperature
         << ',' << t.pressure;
    for (double s : t.stress) csv_ << ',' << s;
    csv_ << ',' << t.broken_bonds << ',' << t.indenter_energy << ',' << t.damage_sum << ',' << t.lammps_ke << ','
         << t.barostat_energy;
    for (double f : t.indenter_force) csv_ << ',' << f;
    for (const auto& g : t.group_force) csv_ << ',' << g[0] << ',' << g[1] << ',' << g[2];
    csv_ << '\n';
  }
  void close() {
    if (!csv_.is_open()) return;
    csv_.close();
    if (!csv_) throw Error(path_ + ": write failed");
  }
  void commit() {
    if (out_) out_->commit();
  }

 private:
  std::string path_;
  std::unique_ptr<io::AtomicOutput> out_;
  std::ofstream csv_;
};

// Positions wrapped into the periodic box (with image counts), velocities, in output order;
// non-periodic directions get the bounding box of the current positions.
Frame node_frame(const Simulation& sim, const std::vector<std::size_t>& order) {
  const std::size_t n = order.size();
  Frame f;
  f.step = sim.step_count();
  f.time = sim.time();
  f.box = sim.box();
  f.x.assign(3 * n, {});
  f.v.assign(3 * n, {});
  f.image.assign(3 * n, {});
  for (std::size_t k = 0; k < n; ++k)
    for (std::size_t c = 0; c < 3; ++c) {
      const std::size_t i = order[k];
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
  for (std::size_t c = 0; c < 3; ++c) {
    if (f.box.periodic[c]) continue;
    double lo = 1e300, hi = -1e300;
    for (std::size_t k = 0; k < n; ++k) {
      lo = std::min(lo, f.x[3 * k + c]);
      hi = std::max(hi, f.x[3 * k + c]);
    }
    f.box.lo[c] = lo;
    f.box.len[c] = std::max(hi - lo, sim.body().lattice_spacing);
  }
  return f;
}

void frame_thermo(Frame& f, const ThermoRow& t) {
  f.has_thermo = true;
  f.thermo.temperature = t.temperature;
  f.thermo.kinetic_energy = t.kinetic;
  f.thermo.potential_energy = t.potential;
  f.thermo.pressure = t.pressure;
  for (std::size_t c = 0; c < 6; ++c) f.thermo.pressure_tensor[c] = -t.stress[c];
}

// One trajectory frame (and stress field frame) of the current state.
struct FrameWriter {
  const RunPlan& plan;
  const std::vector<std::size_t>& order;
  io::H5mdWriter& w;
  StressFieldFrames* fields;  // null: no output.stress_field
  void operator()(const ThermoRow& t) const {
    const Simulation& sim = *plan.sim;
    Frame f = node_frame(sim, order);
    frame_thermo(f, t);
    const auto dmg = sim.damage();
    std::vector<double> d(order.size());
    for (std::size_t k = 0; k < order.size(); ++k) d[k] = dmg[order[k]];
    std::map<std::string, std::vector<double>> per_node{{"damage", d}};
    if (plan.node_stress) per_node["stress"] = ordered_node_stress(sim, order);
    w.append(f, {{"broken_bonds", static_cast<double>(t.broken_bonds)}}, per_node);
    if (fields) fields->add(plan);
  }
};

void report_performance(const RunPlan& plan, double seconds, double cpu_seconds) {
  const Simulation& sim = *plan.sim;
  const std::size_t n = sim.size();
  // LAMMPS counts directed bonds (i->j and j->i); cg-pd stores and evaluates each bond once.
  const double nnz = static_cast<double>(sim.bonds().directed());
  const double bond_bytes = static_cast<double>(sim.bonds().bytes() + sim.model().bytes());
  std::ostringstream msg;
  msg.precision(4);
  msg << plan.steps << " steps in " << seconds
      << " s (time stepping only; CPU time of all threads over the loop, output included, " << cpu_seconds
      << " s): " << (seconds > 0 ? nnz * static_cast<double>(plan.steps) / seconds : 0.0)
      << " directed-bond updates/s; " << n << " nodes, " << nnz << " directed bonds, " << bond_bytes / nnz
      << " bytes per directed bond, " << static_cast<double>(sim.node_bytes()) / static_cast<double>(n)
      << " bytes per node; " << sim.bonds().size() << " bonds stored once, "
      << bond_bytes / static_cast<double>(sim.bonds().size())
      << " bytes per bond (model data included); contact list built " << sim.contacts().builds() << " times";
  info(msg.str());
}

void write_checkpoint_now(const RunPlan& plan) {
  io::AtomicOutput c(plan.checkpoint_path);
  plan.sim->write_checkpoint(c.temp_path());
  c.commit();
}

// run.steps of dynamics: thermo rows every thermo_every steps, frames every dump_every, periodic
// checkpoints, and the final row and frame.
void run_dynamics(const RunPlan& plan, ThermoCsv& csv, const FrameWriter& frame) {
  Simulation& sim = *plan.sim;
  Progress bar("cg-pd", static_cast<std::size_t>(plan.steps));
  double seconds = 0;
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
      if (!std::isfinite(t.total))
        throw Error("step " + std::to_string(sim.step_count()) + ": the energy is not finite (time step too large?)");
      if (th) csv.row(t);
      if (dump) frame(t);
    }
    if (!plan.checkpoint_path.empty() && plan.checkpoint_every > 0 && sim.step_count() % plan.checkpoint_every == 0 &&
        !last)
      write_checkpoint_now(plan);
  }
  const double cpu_seconds = static_cast<double>(std::clock() - c_loop) / CLOCKS_PER_SEC;
  bar.done();
  report_performance(plan, seconds, cpu_seconds);
}

// The final checkpoint (output.checkpoint) with the run's provenance, to its temporary path.
std::unique_ptr<io::AtomicOutput> final_checkpoint(const RunPlan& plan, const io::Provenance& prov) {
  if (plan.checkpoint_path.empty()) return nullptr;
  auto out = std::make_unique<io::AtomicOutput>(plan.checkpoint_path);
  plan.sim->write_checkpoint(out->temp_path());
  const h5::File f = h5::File::open_rw(out->temp_path());
  io::write_provenance(f.root(), prov);
  return out;
}

}  // namespace

void execute(RunPlan& plan, const std::filesystem::path& trajectory, io::Provenance prov) {
  Simulation& sim = *plan.sim;
  for (const auto& f : plan.inputs) prov.add_input(f);
  const std::vector<std::size_t> order = output_order(sim.body());
  io::AtomicOutput out(trajectory);
  ThermoCsv csv(plan.thermo_path, sim.options());
  StressFieldFrames field_frames;
  std::unique_ptr<io::AtomicOutput> field_out;
  if (!plan.stress_field_path.empty()) field_out = std::make_unique<io::AtomicOutput>(plan.stress_field_path);
  {
    io::H5mdWriter w(out.temp_path(), trajectory_meta(sim, prov, order), trajectory_options(plan));
    const FrameWriter frame{plan, order, w, field_out ? &field_frames : nullptr};
    if (plan.restart_path.empty()) sim.setup(true);  // with the energies of the first thermo row
    const ThermoRow t0 = sim.thermo();
    csv.row(t0);
    frame(t0);
    if (plan.static_solve)
      solve_static(
          plan, [&](const ThermoRow& t) { csv.row(t); }, frame);
    else
      run_dynamics(plan, csv, frame);
    w.finish(prov);
  }
  if (field_out) write_stress_field(plan, field_frames, field_out->temp_path(), prov);
  const auto ckpt_out = final_checkpoint(plan, prov);
  csv.close();
  out.commit();
  csv.commit();
  if (field_out) field_out->commit();
  if (ckpt_out) ckpt_out->commit();
}

void write_lammps_data(const Simulation& sim, const std::filesystem::path& path) {
  const Body& b = sim.body();
  const std::size_t n = b.nodes();
  const std::vector<std::size_t> order = output_order(b);
  std::ofstream o(path);
  if (!o) throw Error(path.string() + ": cannot write");
  int ntypes = 1;
  for (auto t : b.species) ntypes = std::max(ntypes, static_cast<int>(t));
  o << "LAMMPS data file (atom_style peri) written by cg-pd\n\n" << n << " atoms\n" << ntypes << " atom types\n\n";
  const Box& bx = sim.box();
  for (std::size_t d = 0; d < 3; ++d) {
    double lo = bx.lo[d], hi = bx.lo[d] + bx.len[d];
    if (!bx.periodic[d]) {
      lo = 1e300;
      hi = -1e300;
      for (std::size_t i = 0; i < n; ++i) {
        lo = std::min(lo, b.x[3 * i + d]);
        hi = std::max(hi, b.x[3 * i + d]);
      }
      lo -= b.lattice_spacing;
      hi += b.lattice_spacing;
    }
    o << fmt(lo) << ' ' << fmt(hi) << ' ' << "xyz"[d] << "lo "
      << "xyz"[d] << "hi\n";
  }
  o << "\nAtoms # peri\n\n";
  for (auto i : order)
    o << b.id[i] << ' ' << b.type(i) << ' ' << fmt(b.volume[i]) << ' ' << fmt(b.density(i)) << ' ' << fmt(b.x[3 * i])
      << ' ' << fmt(b.x[3 * i + 1]) << ' ' << fmt(b.x[3 * i + 2]) << '\n';
  o << "\nVelocities\n\n";
  for (auto i : order)
    o << b.id[i] << ' ' << fmt(sim.v()[3 * i]) << ' ' << fmt(sim.v()[3 * i + 1]) << ' ' << fmt(sim.v()[3 * i + 2])
      << '\n';
  if (!o) throw Error(path.string() + ": write failed");
}

void export_lammps(const Simulation& sim, std::int64_t steps, std::int64_t thermo_every,
                   const std::filesystem::path& dir) {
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
        in << "variable c"
           << "xyz"[d] << " equal \"" << fmt(id.center[du]) << " + step*dt*(" << fmt(id.velocity[du]) << ")\"\n";
        ce[d] = std::string("v_c") + "xyz"[d];
      } else
        ce[d] = fmt(id.center[du]);
    }
    in << "fix 2 all indent " << fmt(id.k) << " sphere " << ce[0] << ' ' << ce[1] << ' ' << ce[2] << ' '
       << fmt(id.radius) << " units box\n";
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
