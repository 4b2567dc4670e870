// FIRE energy minimization on the engine's velocity Verlet step (cg/pd/static.hpp).
#include "cg/pd/static.hpp"

#include <algorithm>
#include <cmath>

#include "cg/core/error.hpp"

namespace cg::pd {
namespace {

struct Fire {
  double dt, dt_max, alpha = 0.1;
  int positive = 0;
  static constexpr int kMin = 5;
  static constexpr double kInc = 1.1, kDec = 0.5, kAlpha0 = 0.1, kFalpha = 0.99;
};

// P = F.v, |F|, |v| over the free nodes (F = V f).
void powers(const Simulation& sim, double& P, double& fn, double& vn) {
  P = fn = vn = 0;
  const auto& g = sim.node_groups();
  const auto& f = sim.force_density();
  const auto& v = sim.v();
  const auto& V = sim.body().volume;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (g[i] != 0) continue;
    for (std::size_t d = 0; d < 3; ++d) {
      const double F = V[i] * f[3 * i + d];
      P += F * v[3 * i + d];
      fn += F * F;
      vn += v[3 * i + d] * v[3 * i + d];
    }
  }
  fn = std::sqrt(fn);
  vn = std::sqrt(vn);
}

// One FIRE update of the free velocities and of dt after an MD step.
void fire_update(Simulation& sim, Fire& s) {
  double P, fn, vn;
  powers(sim, P, fn, vn);
  const auto& g = sim.node_groups();
  const auto& f = sim.force_density();
  const auto& V = sim.body().volume;
  auto& v = sim.v();
  if (P > 0) {
    const double mix = fn > 0 ? s.alpha * vn / fn : 0.0;
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g[i] == 0)
        for (std::size_t d = 0; d < 3; ++d) v[3 * i + d] = (1 - s.alpha) * v[3 * i + d] + mix * V[i] * f[3 * i + d];
    if (++s.positive > Fire::kMin) {
      s.dt = std::min(s.dt * Fire::kInc, s.dt_max);
      s.alpha *= Fire::kFalpha;
    }
  } else {
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g[i] == 0)
        for (std::size_t d = 0; d < 3; ++d) v[3 * i + d] = 0;
    s.positive = 0;
    s.dt *= Fire::kDec;
    s.alpha = Fire::kAlpha0;
  }
  sim.set_time_step(s.dt);
}

double default_tolerance(const Simulation& sim, double rel) {
  ForceInput in;
  in.n = sim.size();
  in.vol = sim.body().volume.data();
  in.half_lc = 0.5 * sim.body().lattice_spacing;
  std::vector<double> k;
  sim.model().node_stiffness(sim.bonds(), in, k);
  const double kmax = k.empty() ? 0.0 : *std::max_element(k.begin(), k.end());
  return rel * kmax * sim.body().lattice_spacing;
}

}  // namespace

void check_static(const Simulation& sim) {
  const Options& o = sim.options();
  if (o.ensemble != "nve") throw UsageError("static: needs run.ensemble = \"nve\" (got '" + o.ensemble + "')");
  for (const auto& bc : o.boundaries) {
    if (bc.kind == BoundaryCondition::Kind::velocity)
      throw UsageError("static: boundary '" + bc.name +
                       "' prescribes a velocity; a static problem takes fixed or displacement groups");
    if (bc.kind == BoundaryCondition::Kind::displacement && bc.ramp > 0)
      throw UsageError("static: boundary '" + bc.name +
                       "' has a ramp; a static problem applies the displacement at once");
  }
  for (double vi : o.indenter.velocity)
    if (o.indenter.enabled && vi != 0)
      throw UsageError("static: the indenter must rest (indenter.velocity = [0, 0, 0])");
}

double max_free_force(const Simulation& sim) {
  const auto& g = sim.node_groups();
  const auto& f = sim.force_density();
  double m = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    if (g[i] == 0)
      m = std::max(m, std::sqrt(f[3 * i] * f[3 * i] + f[3 * i + 1] * f[3 * i + 1] + f[3 * i + 2] * f[3 * i + 2]));
  return m;
}

StaticResult minimize_fire(Simulation& sim, const StaticOptions& opt) {
  check_static(sim);
  if (!(opt.relative_tolerance > 0) || !std::isfinite(opt.relative_tolerance) || !(opt.force_tolerance >= 0) ||
      !std::isfinite(opt.force_tolerance) || opt.max_iterations < 0 || !(opt.dt_max_factor > 0))
    throw UsageError("static: tolerances must be positive and finite, max_iterations >= 0, dt_max_factor > 0");
  const double dt_saved = sim.options().dt, dtc = sim.stable_dt();
  StaticResult r;
  r.tolerance = opt.force_tolerance > 0 ? opt.force_tolerance : default_tolerance(sim, opt.relative_tolerance);
  sim.setup();
  for (auto& v : sim.v()) v = 0;
  Fire s{0.2 * dtc, opt.dt_max_factor * dtc};
  sim.set_time_step(s.dt);
  r.max_force = max_free_force(sim);
  while (r.max_force > r.tolerance && r.iterations < opt.max_iterations) {
    sim.step();
    ++r.iterations;
    r.max_force = max_free_force(sim);
    if (!std::isfinite(r.max_force))
      throw Error("static: the force is not finite after " + std::to_string(r.iterations) + " iterations");
    fire_update(sim, s);
  }
  r.converged = r.max_force <= r.tolerance;
  for (auto& v : sim.v()) v = 0;
  sim.set_time_step(dt_saved);
  return r;
}

}  // namespace cg::pd
