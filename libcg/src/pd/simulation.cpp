#include "cg/pd/simulation.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>
#include <numeric>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/io/hdf5.hpp"
#include "memory.hpp"

namespace cg::pd {
namespace {

inline std::uint64_t splitmix(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Standard normal deviate keyed on (seed, step, id, component).
inline double gauss(std::uint64_t seed, std::int64_t step, std::int64_t id, int d) {
  const std::uint64_t base =
      splitmix(seed ^ splitmix(static_cast<std::uint64_t>(step) * 0x100000001b3ULL ^
                               splitmix(static_cast<std::uint64_t>(id) * 4 + static_cast<std::uint64_t>(d))));
  const std::uint64_t h1 = splitmix(base), h2 = splitmix(base ^ 0xdeadbeefcafef00dULL);
  const double u1 = (static_cast<double>(h1 >> 11) + 0.5) * 0x1.0p-53;
  const double u2 = static_cast<double>(h2 >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

bool in_box(const double* p, const std::array<double, 3>& lo, const std::array<double, 3>& hi) {
  for (std::size_t d = 0; d < 3; ++d)
    if (p[d] < lo[d] || p[d] > hi[d]) return false;
  return true;
}

}  // namespace

Simulation::Simulation(Body body, std::unique_ptr<Model> model, Options opt, Bonds bonds)
    : body_(std::move(body)), model_(std::move(model)), opt_(std::move(opt)), bonds_(std::move(bonds)) {
  complete_for_engine(body_);
  u_ = &cg::units(body_.units);
  if (!(opt_.dt > 0)) throw UsageError("time step must be positive");
  box_ = body_.box;
  per_ = periodicity(box_);
  if (opt_.barostat() && !(per_.p[0] && per_.p[1] && per_.p[2]))
    throw UsageError("ensemble '" + opt_.ensemble + "' needs a body periodic in x, y and z");
  if (bonds_.offsets.empty()) init_bonds();  // else: the bonds given
  reserve_node_heap(body_.nodes(), NodeHeap::engine);
  init_state();
  init_boundaries();
  has_displacement_ = std::find(group_.begin(), group_.end(), std::uint8_t{3}) != group_.end();
  apply_displacement_bcs(0.0);
  apply_velocity_bcs();
  setup_model();
}

// The bonds: the body's own (checked against the model and the ensemble) or, for a body without
// bonds, every pair within the model's horizon.
void Simulation::init_bonds() {
  if (!body_.has_bonds()) {
    bonds_ = build_bonds(body_, model_->horizon());
    // Every pair within the horizon is bonded: the others start farther apart (contact.hpp).
    // Not under NPH: the periodic images move with the box, which u = x - x0 does not see.
    if (!opt_.barostat()) min_unbonded_r0_ = model_->horizon();
  } else {
    std::size_t self = 0;
    bonds_ = bonds_from_body(body_, &self);
    // A bond of a node to its own periodic image exerts no force while the box is fixed; under
    // NPH it would stress the box, which the engine does not model.
    // The central models find a bond's current vector by the minimum image: right only for bonds
    // shorter than half the periodic box (body.h5 bonds of a small cell can be longer).
    if (!model_->image_aware())
      for (std::size_t q = 0; q < bonds_.origin.size(); ++q) {
        const std::int64_t e = bonds_.origin[q];
        if (e < 0) continue;
        for (std::size_t d = 0; d < 3; ++d)
          if (per_.p[d] && std::abs(body_.zeta[3 * static_cast<std::size_t>(e) + d]) > 0.45 * per_.len[d])
            throw UsageError(body_.source + ": a bond spans " +
                             std::to_string(body_.zeta[3 * static_cast<std::size_t>(e) + d]) + " along " + "xyz"[d] +
                             ", more than 0.45 of the periodic box (" + std::to_string(per_.len[d]) + "); model '" +
                             model_->name() + "' needs shorter bonds (a larger cell), linear_tensor does not");
      }
    if (self > 0 && opt_.barostat())
      throw UsageError(body_.source + ": " + std::to_string(self) +
                       " bond entries join a node to its own periodic image; ensemble '" + opt_.ensemble +
                       "' needs a body without them (a larger cell)");
  }
}

// Positions, velocities, forces and per-node arrays at the start.
void Simulation::init_state() {
  const std::size_t n = body_.nodes();
  dim_ = body_.dimension;
  for (const auto& w : opt_.walls)
    if (w.axis >= dim_)
      throw UsageError("wall along " + std::string(1, "xyz"[w.axis]) + ": the body is " + std::to_string(dim_) +
                       "-dimensional");
  x_ = body_.x;
  v_ = body_.velocity.empty() ? std::vector<double>(3 * n, 0.0) : body_.velocity;
  // A d-dimensional body moves in its first d coordinates only.
  for (std::size_t i = 0; i < n; ++i)
    for (auto d = static_cast<std::size_t>(dim_); d < 3; ++d) v_[3 * i + d] = 0;
  f_.assign(3 * n, 0.0);
  a_.assign(3 * n, 0.0);
  s0_.assign(n, DBL_MAX);  // LAMMPS: no bond breaks in the setup force call
  s0_new_.assign(n, DBL_MAX);
  s0_min_ = DBL_MAX;
  accel_scale_.resize(n);
  for (std::size_t i = 0; i < n; ++i) accel_scale_[i] = u_->ftm2v / body_.density(i);
  energy_.assign(n, 0.0);
  if (body_.no_fail.size() != n) body_.no_fail.assign(n, 0);
}

// Boundary groups: fixed, velocity, displacement (group_ 1, 2, 3) and body forces.
void Simulation::init_boundaries() {
  const std::size_t n = body_.nodes();
  group_.assign(n, 0);
  group_velocity_.assign(n, {0, 0, 0});
  group_bc_.assign(n, -1);
  bc_nodes_.assign(opt_.boundaries.size(), {});
  for (std::size_t q = 0; q < opt_.boundaries.size(); ++q) {
    const auto& bc = opt_.boundaries[q];
    if (bc.kind == BoundaryCondition::Kind::displacement && !(bc.ramp >= 0))
      throw UsageError("boundary '" + bc.name + "': ramp must be >= 0");
    for (std::size_t i = 0; i < n; ++i) {
      if (!in_box(&body_.x[3 * i], bc.lo, bc.hi)) continue;
      bc_nodes_[q].push_back(static_cast<std::uint32_t>(i));
      switch (bc.kind) {
        case BoundaryCondition::Kind::fixed:
          group_[i] = 1;
          for (int d = 0; d < 3; ++d) v_[3 * i + d] = 0;
          break;
        case BoundaryCondition::Kind::velocity:
          group_[i] = 2;
          group_velocity_[i] = bc.value;
          break;
        case BoundaryCondition::Kind::displacement:
          group_[i] = 3;
          break;
        case BoundaryCondition::Kind::body_force:
          if (body_force_.empty()) body_force_.assign(3 * n, 0.0);
          for (std::size_t d = 0; d < 3; ++d) body_force_[3 * i + d] += bc.value[d];
          break;
      }
      if (bc.kind != BoundaryCondition::Kind::body_force) group_bc_[i] = static_cast<std::int32_t>(q);
    }
    if (bc_nodes_[q].empty()) throw UsageError("boundary '" + bc.name + "': its region contains no node");
  }
}

// The model's per-bond data (set up on the reference positions) and the contact parameters.
void Simulation::setup_model() {
  const std::size_t n = body_.nodes();
  uniform_volume_ =
      std::all_of(body_.volume.begin(), body_.volume.end(), [&](double v) { return v == body_.volume[0]; });
  ForceInput in;
  in.n = n;
  in.x = x_.data();
  in.x0 = body_.x.data();
  in.vol = body_.volume.data();
  in.no_fail = body_.no_fail.data();
  in.per = per_;
  in.half_lc = 0.5 * body_.lattice_spacing;
  in.s0 = s0_.data();
  set_images(bonds_, body_.x.data(), per_);  // periodic: each bond's image, no rounding per bond in the loops
  model_->setup(bonds_, in, body_);
  bonds_.origin.clear();  // the models have taken their per-bond data
  bonds_.origin.shrink_to_fit();
  cparams_.c = model_->contact_micromodulus();
  cparams_.delta = model_->horizon();
  cparams_.lc = body_.lattice_spacing;
  if (opt_.contact_skin <= 0) opt_.contact_skin = 0.5 * body_.lattice_spacing;
}

void Simulation::apply_velocity_bcs() {
  for (std::size_t i = 0; i < body_.nodes(); ++i) {
    if (group_[i] == 1)
      for (int d = 0; d < 3; ++d) v_[3 * i + d] = 0;
    else if (group_[i] == 2)
      for (std::size_t d = 0; d < 3; ++d) v_[3 * i + d] = group_velocity_[i][d];
  }
}

void Simulation::displace_node(std::size_t i, double t) {
  const auto& bc = opt_.boundaries[static_cast<std::size_t>(group_bc_[i])];
  const bool ramping = bc.ramp > 0 && t < bc.ramp;
  const double r = ramping ? t / bc.ramp : 1.0;
  const double rdot = ramping ? 1.0 / bc.ramp : 0.0;
  for (std::size_t d = 0; d < 3; ++d) {
    x_[3 * i + d] = body_.x[3 * i + d] + bc.value[d] * r;
    v_[3 * i + d] = bc.value[d] * rdot;
  }
}

void Simulation::apply_displacement_bcs(double t) {
  for (std::size_t i = 0; i < body_.nodes(); ++i)
    if (group_[i] == 3) displace_node(i, t);
}

double Simulation::stable_dt() const {
  ForceInput in;
  in.n = body_.nodes();
  in.vol = body_.volume.data();
  in.half_lc = 0.5 * body_.lattice_spacing;
  double dt = DBL_MAX;
  std::vector<double> stiff;
  model_->node_stiffness(bonds_, in, stiff);
  for (std::size_t i = 0; i < body_.nodes(); ++i) {
    const double k = stiff[i];
    if (k > 0) dt = std::min(dt, std::sqrt(2.0 * body_.density(i) / (k * u_->ftm2v)));
  }
  return dt;
}

void Simulation::forces(bool energy, bool allow_break, bool external_set) {
  const std::size_t n = body_.nodes();
  if (!external_set) set_external(energy, time());
  if (energy) std::fill(energy_.begin(), energy_.end(), 0.0);
  per_.len[0] = box_.len[0];
  per_.len[1] = box_.len[1];
  per_.len[2] = box_.len[2];
  // Contact: the bond loop takes the bonded pairs when the model can, the list the others.
  const bool in_loop = opt_.contact && model_->bond_loop_contact();
  contact_pairs_ = 0;
  if (opt_.contact) {
    if (external_set ? contact_stale_ : contacts_.stale(x_.data(), n))
      contacts_.build(x_.data(), body_.x.data(), n, per_, peri::kContactReach * body_.lattice_spacing,
                      opt_.contact_skin, in_loop ? &bonds_ : nullptr, in_loop ? min_unbonded_r0_ : 0.0);
    contact_pairs_ = contact_forces(contacts_, cparams_, x_.data(), body_.x.data(), body_.volume.data(), n, per_,
                                    f_.data(), energy ? energy_.data() : nullptr);
  }
  ForceInput in;
  in.n = n;
  in.x = x_.data();
  in.x0 = body_.x.data();
  in.vol = body_.volume.data();
  in.no_fail = body_.no_fail.data();
  in.per = per_;
  in.half_lc = 0.5 * body_.lattice_spacing;
  in.s0 = s0_.data();
  in.uniform_volume = uniform_volume_;
  in.s0_min = s0_min_;
  in.contact = in_loop ? &cparams_ : nullptr;
  ForceOutput out;
  out.f = f_.data();
  out.s0_new = s0_new_.data();
  out.energy = energy ? energy_.data() : nullptr;
  out.accel = a_.data();
  out.accel_scale = accel_scale_.data();
  in.allow_break = allow_break;
  if (allow_break) broken_known_ = kUnknown;
  model_->compute(bonds_, in, out);
  contact_pairs_ += out.contacts;
  for (int c = 0; c < 6; ++c) virial_[c] = out.virial[c];
  energy_valid_ = energy;  // the kernels sum the virial in energy mode only
  if (allow_break) {
    s0_.swap(s0_new_);
    s0_min_ = out.s0_new_min_done ? out.s0_new_min : *std::min_element(s0_.begin(), s0_.end());
  }
  if (!out.accel_done) {
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
    for (std::size_t i = 0; i < n; ++i) {
      const double sc = accel_scale_[i];
      a_[3 * i] = f_[3 * i] * sc;
      a_[3 * i + 1] = f_[3 * i + 1] * sc;
      a_[3 * i + 2] = f_[3 * i + 2] * sc;
    }
  }
  if (dim_ < 3)
    for (std::size_t i = 0; i < n; ++i)
      for (auto d = static_cast<std::size_t>(dim_); d < 3; ++d) f_[3 * i + d] = a_[3 * i + d] = 0;
}

double Simulation::measure() const {
  if (per_.p[0] && per_.p[1] && per_.p[2] && dim_ == 3) return box_.volume();
  bool periodic = true;
  double m = 1;
  for (int d = 0; d < dim_; ++d) {
    periodic = periodic && per_.p[d];
    m *= box_.len[static_cast<std::size_t>(d)];
  }
  if (periodic) return m;
  double v = 0;
  for (double vi : body_.volume) v += vi;
  return v;
}

Simulation::External Simulation::external(double t) {
  External e;
  e.x = x_.data();
  e.f = f_.data();
  e.body_force = body_force_.empty() ? nullptr : body_force_.data();
  if (opt_.indenter.enabled) {
    const auto& id = opt_.indenter;
    e.indenter = true;
    for (std::size_t d = 0; d < 3; ++d) e.c[d] = id.center[d] + t * id.velocity[d];
    e.radius = id.radius;
    // r >= radius exactly when r^2 >= radius^2 rounded up: a margin keeps every node the exact
    // test (dr < 0) would take; no square root for the many nodes away from it.
    e.r2 = id.radius * id.radius * (1.0 + 1e-12);
    e.k = id.k;
  }
  e.walls = opt_.walls.empty() ? nullptr : &opt_.walls;
  return e;
}

void Simulation::set_external(bool energy, double t) {
  const std::size_t n = body_.nodes();
  const External ext = external(t);
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) ext.apply(i);
  if (!energy) return;
  // Energies (thermo rows only): serial sums in node order.
  indenter_energy_ = 0;
  indenter_force_ = {0, 0, 0};
  wall_energy_ = 0;
  if (opt_.indenter.enabled) {
    const auto& id = opt_.indenter;
    const double cx = id.center[0] + t * id.velocity[0], cy = id.center[1] + t * id.velocity[1],
                 cz = id.center[2] + t * id.velocity[2];
    for (std::size_t i = 0; i < n; ++i) {
      const double dx = x_[3 * i] - cx, dy = x_[3 * i + 1] - cy, dz = x_[3 * i + 2] - cz;
      const double dr = std::sqrt(dx * dx + dy * dy + dz * dz) - id.radius;
      if (dr < 0.0) {
        indenter_energy_ -= body_.volume[i] * id.k / 3.0 * dr * dr * dr;
        // on the indenter: minus the node's force V k dr^2 (x - c)/r (LAMMPS' f_ID[1..3])
        const double g = body_.volume[i] * id.k * dr * dr / (dr + id.radius);
        indenter_force_[0] -= g * dx;
        indenter_force_[1] -= g * dy;
        indenter_force_[2] -= g * dz;
      }
    }
  }
  for (const auto& w : opt_.walls) {
    const auto ax = static_cast<std::size_t>(w.axis);
    for (std::size_t i = 0; i < n; ++i) {
      const double d = (x_[3 * i + ax] - w.position) * w.side;
      if (d < 0) wall_energy_ -= body_.volume[i] * w.k / 3.0 * d * d * d;
    }
  }
}

void Simulation::thermostat() {
  if (!opt_.langevin()) return;
  const std::size_t n = body_.nodes();
  const double kT = u_->boltz * opt_.temperature / u_->mvv2e;
  const double tau = opt_.tau, dt = opt_.dt;
  const auto seed = opt_.seed;
  const std::int64_t st = step_;
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    if (group_[i] != 0) continue;
    const double m = body_.mass[i];
    const double sig = std::sqrt(2.0 * kT / (m * tau * dt));
    for (int d = 0; d < dim_; ++d)
      a_[3 * i + static_cast<std::size_t>(d)] +=
          -v_[3 * i + static_cast<std::size_t>(d)] / tau + sig * gauss(seed, st, body_.id[i], d);
  }
}

void Simulation::setup(bool energy) {
  forces(energy, true);
  thermostat();
  setup_done_ = true;
}

void Simulation::step() {
  if (!setup_done_) setup();
  if (opt_.barostat())
    step_barostat();
  else
    step_fixed_box();
}

// The second half kick of the free nodes.
void Simulation::final_kick(double h) {
  const std::size_t n = body_.nodes();
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
  for (std::size_t i = 0; i < n; ++i) {
    if (group_[i] != 0) continue;
    for (std::size_t d = 0; d < 3; ++d) v_[3 * i + d] += h * a_[3 * i + d];
  }
}

void Simulation::step_fixed_box() {
  const std::size_t n = body_.nodes();
  const double dt = opt_.dt, h = 0.5 * dt;
  // One pass over the nodes: half kick, drift, prescribed displacements, the external forces
  // at the new positions and time (f starts from them), and the contact list's skin test.
  const double t1 = static_cast<double>(step_ + 1) * dt;
  const External ext = external(t1);
  const double* xb = opt_.contact ? contacts_.xbuild(n) : nullptr;
  const double lim2 = contacts_.stale_distance2();
  int stale = opt_.contact && xb == nullptr ? 1 : 0;
  // Two loops in one parallel region; the same static schedule gives each thread the same
  // nodes in both (nowait: a node's second pass needs only its own first).
#pragma omp parallel if (n >= kOmpMinNodes)
  {
    {
      // Branch-free (vectorizes): free nodes kick, all but fixed ones drift; adding the
      // masked (h a) 0 or (dt v) 0 leaves the others bitwise as they were.
      double* __restrict x = x_.data();
      double* __restrict v = v_.data();
      const double* __restrict a = a_.data();
      const std::uint8_t* __restrict grp = group_.data();
#pragma omp for schedule(static) nowait
      for (std::size_t i = 0; i < n; ++i) {
        const double kick = grp[i] == 0 ? 1.0 : 0.0, drift = grp[i] != 1 ? 1.0 : 0.0;
        for (std::size_t d = 0; d < 3; ++d) {
          v[3 * i + d] += (h * a[3 * i + d]) * kick;
          x[3 * i + d] += (dt * v[3 * i + d]) * drift;
        }
      }
    }
    if (has_displacement_) {
#pragma omp for schedule(static) nowait
      for (std::size_t i = 0; i < n; ++i)
        if (group_[i] == 3) displace_node(i, t1);
    }
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n; ++i) ext.apply(i);
    if (xb != nullptr) {
      const double* __restrict xx = x_.data();
#pragma omp for schedule(static) reduction(| : stale) nowait
      for (std::size_t i = 0; i < n; ++i) {
        const double dx = xx[3 * i] - xb[3 * i], dy = xx[3 * i + 1] - xb[3 * i + 1], dz = xx[3 * i + 2] - xb[3 * i + 2];
        stale |= dx * dx + dy * dy + dz * dz > lim2 ? 1 : 0;
      }
    }
  }
  contact_stale_ = stale != 0;
  ++step_;
  forces(false, true, true);
  thermostat();
  final_kick(h);
}

// NPH/NPT: the barostat's half kicks around a kick-drift-kick step in the moving box.
void Simulation::step_barostat() {
  const std::size_t n = body_.nodes();
  const double dt = opt_.dt, h = 0.5 * dt;
  barostat_kick(h);
  {
    // Kick, then drift with the box's strain rate e held for the step: the exact flow of
    // x' = v + e (x - lo), v' = -e v, x(dt) = lo + g (x - lo) + v sinh(e dt) / e, v(dt) = v / g,
    // g = exp(e dt). Between the barostat's half kicks the step is symmetric (second order).
    const double e = eps_rate_, g = std::exp(e * dt), c = 1.0 / g;
    const double sh = std::abs(e * dt) > 1e-6 ? std::sinh(e * dt) / e : dt * (1 + (e * dt) * (e * dt) / 6);
    const auto D = static_cast<std::size_t>(dim_);
#pragma omp parallel for schedule(static) if (n >= kOmpMinNodes)
    for (std::size_t i = 0; i < n; ++i) {
      const bool moves = group_[i] != 1;
      for (std::size_t d = 0; d < 3; ++d) {
        const std::size_t k = 3 * i + d;
        if (group_[i] == 0) v_[k] += h * a_[k];
        if (d >= D) {
          if (moves) x_[k] += dt * v_[k];
          continue;
        }
        x_[k] = box_.lo[d] + (x_[k] - box_.lo[d]) * g + (moves ? sh * v_[k] : 0.0);
        v_[k] *= c;
      }
    }
    for (std::size_t d = 0; d < D; ++d) box_.len[d] *= g;
  }
  ++step_;
  apply_displacement_bcs(time());
  forces(true, true);  // energy mode: the kernels accumulate the virial the barostat needs
  thermostat();
  final_kick(h);
  barostat_kick(h);
}

// W eps'' = d Vol (P - P0) / nktv2p, P from the current velocities and the virial of the last
// energy-mode force evaluation at the current positions (made here when there is none).
void Simulation::barostat_kick(double h) {
  ensure_energies();
  const std::size_t n = body_.nodes();
  double mv2 = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t d = 0; d < static_cast<std::size_t>(dim_); ++d)
      mv2 += body_.mass[i] * v_[3 * i + d] * v_[3 * i + d];
  double w = 0;
  for (std::size_t d = 0; d < static_cast<std::size_t>(dim_); ++d) w += virial_[d];
  const double vol = measure();
  const double pressure = (mv2 * u_->mvv2e + w) / (dim_ * vol) * u_->nktv2p;
  eps_rate_ += h * dim_ * vol * (pressure - opt_.pressure) / (u_->nktv2p * opt_.piston_mass);
}

void Simulation::run(std::int64_t steps) {
  for (std::int64_t s = 0; s < steps; ++s) step();
}

PairForces Simulation::pair_forces() const {
  ForceInput in;
  in.n = body_.nodes();
  in.x = x_.data();
  in.x0 = body_.x.data();
  in.vol = body_.volume.data();
  in.no_fail = body_.no_fail.data();
  in.per = periodicity(box_);
  in.half_lc = 0.5 * body_.lattice_spacing;
  in.s0 = s0_.data();
  PairForces p;
  model_->pair_forces(bonds_, in, periodicity(body_.box), p);
  return p;
}

std::vector<double> Simulation::node_stress() const {
  std::vector<double> s = pd::node_stress(pair_forces(), body_.volume.data(), body_.nodes());
  for (double& v : s) v *= u_->nktv2p;
  return s;
}

void Simulation::compute_forces_only() { forces(false, false); }

void Simulation::set_time_step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw UsageError("time step must be positive and finite");
  opt_.dt = dt;
  if (opt_.langevin() && !(opt_.tau > 0)) opt_.tau = 100 * dt;
}

void Simulation::stretch_box(const std::array<double, 3>& s) {
  for (std::size_t d = 0; d < 3; ++d)
    if (!(s[d] > 0) || !std::isfinite(s[d])) throw UsageError("stretch_box: stretches must be positive and finite");
  for (std::size_t k = 0; k < x_.size(); ++k) {
    const std::size_t d = k % 3;
    x_[k] = box_.lo[d] + (x_[k] - box_.lo[d]) * s[d];
  }
  for (std::size_t d = 0; d < 3; ++d) box_.len[d] *= s[d];
  contact_stale_ = true;
  energy_valid_ = false;
}

void Simulation::ensure_energies() {
  if (energy_valid_) return;
  // A force evaluation with energy accumulation that leaves f, a and the bonds as they were
  // (buffers kept between calls: no allocation per thermo row).
  f_save_ = f_;
  a_save_ = a_;
  forces(true, false);
  f_.swap(f_save_);
  a_.swap(a_save_);
}

ThermoRow Simulation::thermo() {
  ensure_energies();
  ThermoRow t;
  t.step = step_;
  t.time = time();
  const std::size_t n = body_.nodes();
  double ke = 0, lke = 0, pe = 0;
  double kt[6] = {0, 0, 0, 0, 0, 0};
  std::size_t nfree = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = body_.mass[i];
    const double* v = &v_[3 * i];
    const double v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    ke += 0.5 * m * v2;
    lke += 0.5 * body_.density(i) * v2;
    pe += body_.volume[i] * energy_[i];
    kt[0] += m * v[0] * v[0];
    kt[1] += m * v[1] * v[1];
    kt[2] += m * v[2] * v[2];
    kt[3] += m * v[0] * v[1];
    kt[4] += m * v[0] * v[2];
    kt[5] += m * v[1] * v[2];
    if (group_[i] == 0) ++nfree;
  }
  t.kinetic = ke * u_->mvv2e;
  t.lammps_ke = lke * u_->mvv2e;
  t.potential = pe + wall_energy_;
  t.total = t.kinetic + t.potential;
  t.indenter_energy = indenter_energy_;
  t.indenter_force = indenter_force_;
  const double dof = dim_ * static_cast<double>(nfree) - opt_.extra_dof;
  t.temperature = dof > 0 ? 2.0 * t.kinetic / (dof * u_->boltz) : 0.0;
  const double vol = measure();
  t.volume = vol;
  for (int c = 0; c < 6; ++c)
    t.stress[static_cast<std::size_t>(c)] = -(kt[c] * u_->mvv2e + virial_[c]) / vol * u_->nktv2p;
  double tr = 0;
  for (std::size_t c = 0; c < static_cast<std::size_t>(dim_); ++c) tr += t.stress[c];
  t.pressure = -tr / dim_;
  if (opt_.barostat())
    t.barostat_energy = 0.5 * opt_.piston_mass * eps_rate_ * eps_rate_ + opt_.pressure * vol / u_->nktv2p;
  t.broken_bonds = broken_bonds();
  t.group_force.assign(bc_nodes_.size(), {0, 0, 0});
  for (std::size_t q = 0; q < bc_nodes_.size(); ++q)
    for (const std::uint32_t i : bc_nodes_[q])
      for (std::size_t d = 0; d < 3; ++d) t.group_force[q][d] += f_[3 * i + d] * body_.volume[i];
  for (double d : damage()) t.damage_sum += d;
  return t;
}

std::size_t Simulation::broken_bonds() const {
  if (broken_known_ == kUnknown) broken_known_ = bonds_.broken_count();
  return broken_known_;
}

std::size_t Simulation::node_bytes() const {
  const std::size_t n = body_.nodes();
  std::size_t b =
      n * (sizeof(std::int64_t) + sizeof(std::int32_t) + 3 * sizeof(double) * 2 + 2 * sizeof(double) + 1);  // body
  b += x_.size() * 8 + v_.size() * 8 + f_.size() * 8 + a_.size() * 8 + s0_.size() * 8 + s0_new_.size() * 8 +
       energy_.size() * 8;
  b += f_save_.size() * 8 + a_save_.size() * 8;
  b += group_.size() + group_velocity_.size() * 24 + group_bc_.size() * 4 + body_force_.size() * 8;
  for (const auto& g : bc_nodes_) b += g.size() * 4;
  b += contacts_.offsets().size() * 8 + contacts_.partners().size() * 4 + 3 * n * 8;
  return b;
}

void Simulation::write_checkpoint(const std::filesystem::path& path) const {
  const h5::File f = h5::File::create(path);
  const h5::Group g = f.root().create("checkpoint");
  g.set_attr("schema_version", std::int64_t{2});  // 2: one broken flag per bond (each pair once)
  g.set_attr("model", model_->describe());
  g.set_attr("step", step_);
  g.set_attr("eps_rate", eps_rate_);
  g.set_attr("box_len", std::vector<double>{box_.len[0], box_.len[1], box_.len[2]});
  const auto n = static_cast<hsize_t>(body_.nodes());
  g.write("id", body_.id, {n});
  g.write("x", x_, {n, 3});
  g.write("v", v_, {n, 3});
  g.write("a", a_, {n, 3});
  g.write("f", f_, {n, 3});
  g.write("s0", s0_, {n});
  g.write("broken", bonds_.broken_flags(), {static_cast<hsize_t>(bonds_.size())});
}

namespace {
// A checkpoint dataset of shape [n] or [n, 3] whose values are finite (s0: not NaN; +inf is
// "no failure"), named "file:/checkpoint/name: node id I: ..." when not.
std::vector<double> checkpoint_array(const h5::Group& g, const std::string& where, const std::string& name,
                                     const std::vector<std::int64_t>& id, std::size_t per) {
  std::vector<hsize_t> dims;
  auto v = g.read<double>(name, &dims);
  const std::vector<hsize_t> want = per == 1 ? std::vector<hsize_t>{id.size()} : std::vector<hsize_t>{id.size(), per};
  if (dims != want)
    throw Error(where + "/" + name + ": shape does not match the body's " + std::to_string(id.size()) + " nodes");
  for (std::size_t k = 0; k < v.size(); ++k) {
    const bool ok =
        name == "s0" ? !std::isnan(v[k]) && v[k] > -std::numeric_limits<double>::infinity() : std::isfinite(v[k]);
    if (!ok)
      throw Error(where + "/" + name + ": node id " + std::to_string(id[k / per]) + ": not finite (" +
                  format_value(v[k]) + ")");
  }
  return v;
}
}  // namespace

void Simulation::read_checkpoint(const std::filesystem::path& path) {
  const h5::File f = h5::File::open_read(path);
  const std::string where = path.string() + ":/checkpoint";
  if (!f.root().exists("checkpoint")) throw Error(where + ": missing (not a cg-pd checkpoint)");
  const h5::Group g = f.root().open("checkpoint");
  const auto version = g.attr_int("schema_version");
  if (version != 2)
    throw Error(where + ": schema version " + std::to_string(version) + " (this cg-pd reads version 2)");
  if (g.attr_string("model") != model_->describe())
    throw Error(where + ": written for '" + g.attr_string("model") + "', this run uses '" + model_->describe() + "'");
  const auto id = g.read<std::int64_t>("id");
  if (id != body_.id) throw Error(where + "/id: the checkpoint's nodes differ from this body's");
  auto x = checkpoint_array(g, where, "x", id, 3), v = checkpoint_array(g, where, "v", id, 3);
  auto a = checkpoint_array(g, where, "a", id, 3), fo = checkpoint_array(g, where, "f", id, 3);
  auto s0 = checkpoint_array(g, where, "s0", id, 1);
  const auto br = g.read<std::uint8_t>("broken");
  if (br.size() != bonds_.size()) throw Error(where + "/broken: the bond count differs from this body's");
  for (std::size_t k = 0; k < br.size(); ++k)
    if (br[k] > 1)
      throw Error(where + "/broken: bond " + std::to_string(k) + ": flag " + std::to_string(br[k]) + " is not 0 or 1");
  const auto step = g.attr_int("step");
  if (step < 0) throw Error(where + "@step: negative (" + std::to_string(step) + ")");
  const double eps_rate = g.attr_double("eps_rate");
  if (!std::isfinite(eps_rate)) throw Error(where + "@eps_rate: not finite (" + format_value(eps_rate) + ")");
  const auto L = g.attr_doubles("box_len");
  if (L.size() != 3) throw Error(where + "@box_len: expected 3 values");
  for (const double l : L)
    if (!(l > 0) || !std::isfinite(l))
      throw Error(where + "@box_len: must be positive and finite (got " + format_value(l) + ")");
  // Everything is checked: only now does the state change.
  x_ = std::move(x);
  v_ = std::move(v);
  a_ = std::move(a);
  f_ = std::move(fo);
  s0_ = std::move(s0);
  s0_min_ = *std::min_element(s0_.begin(), s0_.end());
  bonds_.set_broken_flags(br);
  broken_known_ = kUnknown;
  step_ = step;
  eps_rate_ = eps_rate;
  for (std::size_t d = 0; d < 3; ++d) box_.len[d] = L[d];
  energy_valid_ = false;
  setup_done_ = true;
}

}  // namespace cg::pd
