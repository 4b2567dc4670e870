#include "cg/dispersion/pd_analytic.hpp"

#include <gsl/gsl_sf_expint.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/peri.hpp"
#include "cg/core/units.hpp"

namespace cg::dispersion {
namespace {
constexpr double kPi = std::numbers::pi;

void positive(double v, const std::string& where, const std::string& key) {
  if (!(v > 0) || !std::isfinite(v)) throw UsageError(where + "." + key + ": must be positive and finite");
}

// 1 - sin(x)/x without cancellation.
double one_minus_sinc(double x) {
  if (std::abs(x) < 0.1) {
    const double x2 = x * x;
    return x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42 * (1 - x2 / 72)));
  }
  return 1 - std::sin(x) / x;
}

// The brackets of the 3D PMB dispersion divided by x^5 (series for small x).
double pmb3d_bracket(double x, bool longitudinal) {
  if (x < 1.0) {
    double s = 0, term = 1;  // term = x^(2n-4) / (2n+1)!, n = 2, 3, ...
    for (int n = 2; n < 14; ++n) {
      if (n == 2)
        term = 1.0 / 120.0;
      else
        term *= -x * x / ((2.0 * n) * (2.0 * n + 1));
      s += (longitudinal ? 12.0 * n - 6 : 6.0) * term;
    }
    return s;
  }
  const double x5 = std::pow(x, 5);
  return longitudinal ? (x * x * x + 6 * x * (1 + std::cos(x)) - 12 * std::sin(x)) / x5
                      : (x * x * x - 6 * x + 6 * std::sin(x)) / x5;
}
}  // namespace

double cin(double x) {
  x = std::abs(x);
  if (x < 2.0) {
    // sum_k>=1 (-1)^(k+1) x^(2k) / (2k (2k)!)
    double s = 0, p = 1;  // p = x^(2k)/(2k)!
    for (int k = 1; k < 30; ++k) {
      p *= x * x / ((2.0 * k - 1) * (2.0 * k));
      const double t = p / (2.0 * k);
      s += (k % 2 ? t : -t);
      if (t < 1e-18 * s) break;
    }
    return s;
  }
  return std::numbers::egamma + std::log(x) - gsl_sf_Ci(x);
}

void validate(const ClosedForm& cf) {
  positive(cf.density, cf.where, "density");
  if (cf.dimension == 3) {
    if (cf.micromodulus != "pmb")
      throw UsageError(cf.where + ".micromodulus: the 3D closed form exists for \"pmb\" only");
    positive(cf.c, cf.where, "c");
    positive(cf.horizon, cf.where, "horizon");
    return;
  }
  if (cf.dimension != 1)
    throw UsageError(cf.where + ".dimension: closed forms are 1D (constant, pmb, gaussian) or 3D (pmb)");
  positive(cf.modulus, cf.where, "modulus");
  if (cf.micromodulus == "gaussian")
    positive(cf.length, cf.where, "length");
  else if (cf.micromodulus == "constant" || cf.micromodulus == "pmb")
    positive(cf.horizon, cf.where, "horizon");
  else
    throw UsageError(cf.where + ".micromodulus: expected constant, pmb or gaussian, got '" + cf.micromodulus + "'");
}

std::vector<double> closed_form_omega2(const ClosedForm& cf, double kappa) {
  const double ftm2v = cg::units(cf.units).ftm2v;
  kappa = std::abs(kappa);
  if (cf.dimension == 3) {
    // (2 pi c / (3 delta kappa^3)) x^5 b(x) = (2 pi c delta^4 kappa^2 / 3) b(x)
    const double x = kappa * cf.horizon,
                 pre = 2 * kPi * cf.c * std::pow(cf.horizon, 4) * kappa * kappa / 3 / cf.density * ftm2v;
    const double T = pre * pmb3d_bracket(x, false), L = pre * pmb3d_bracket(x, true);
    return {T, T, L};
  }
  const double E = cf.modulus, rho = cf.density;
  if (cf.micromodulus == "constant")
    return {ftm2v * 6 * E / (rho * cf.horizon * cf.horizon) * one_minus_sinc(kappa * cf.horizon)};
  if (cf.micromodulus == "pmb") return {ftm2v * 4 * E / (rho * cf.horizon * cf.horizon) * cin(kappa * cf.horizon)};
  const double l = cf.length;
  return {ftm2v * 4 * E / (rho * l * l) * -std::expm1(-kappa * kappa * l * l / 4)};
}

Curve closed_form_curve(const ClosedForm& cf, const std::vector<KPoint>& points) {
  validate(cf);
  Curve c;
  c.kind = "closed_form";
  c.method = std::to_string(cf.dimension) + "D " + cf.micromodulus;
  c.units = cf.units;
  c.nbranch = cf.dimension == 3 ? 3 : 1;
  c.points = points;
  c.crystal.units = cf.units;
  c.crystal.dimension = cf.dimension;
  c.crystal.tau =
      std::vector<Eigen::Vector3d>(c.nbranch / static_cast<std::size_t>(cf.dimension), Eigen::Vector3d::Zero());
  c.crystal.mass.assign(c.crystal.tau.size(), cf.density);
  c.crystal.species.assign(c.crystal.tau.size(), 0);
  for (const auto& p : points) {
    const double kappa = cf.dimension == 1 ? p.q[0] : p.q.norm();
    for (double w2 : closed_form_omega2(cf, kappa)) c.omega.push_back(w2 >= 0 ? std::sqrt(w2) : -std::sqrt(-w2));
  }
  std::ostringstream o;
  o << "closed form, " << c.method << " micromodulus, density " << cf.density;
  if (cf.dimension == 1)
    o << ", E = m_2 = " << cf.modulus;
  else
    o << ", c = " << cf.c;
  o << (cf.micromodulus == "gaussian" ? ", l = " + std::to_string(cf.length)
                                      : ", horizon " + std::to_string(cf.horizon));
  c.notes.push_back(o.str());
  return c;
}

ForceConstants pd_lattice_force_constants(const PdLattice& pl) {
  positive(pl.c, pl.where, "c");
  positive(pl.horizon, pl.where, "horizon");
  positive(pl.spacing, pl.where, "spacing");
  positive(pl.density, pl.where, "density");
  if (pl.model != "linear" && pl.model != "pmb")
    throw UsageError(pl.where + ".model: expected \"linear\" or \"pmb\" (bond-based, small amplitudes), got '" +
                     pl.model + "'");
  if (pl.dimension < 1 || pl.dimension > 3) throw UsageError(pl.where + ".dimension: must be 1, 2 or 3");
  if (pl.horizon < pl.spacing) throw UsageError(pl.where + ".horizon: smaller than the lattice spacing (no bonds)");
  const double lc = pl.spacing, delta = pl.horizon;
  const double V = pl.volume > 0 ? pl.volume : std::pow(lc, pl.dimension);
  ForceConstants fc;
  Crystal& cr = fc.crystal;
  cr.units = pl.units;
  cr.dimension = pl.dimension;
  cr.cell = lc * Eigen::Matrix3d::Identity();
  cr.tau = {Eigen::Vector3d::Zero()};
  cr.mass = {pl.density * V};
  cr.species = {1};
  const int n = static_cast<int>(std::ceil(delta / lc)) + 1;
  const int ny = pl.dimension > 1 ? n : 0, nz = pl.dimension > 2 ? n : 0;
  for (int i = -n; i <= n; ++i)
    for (int j = -ny; j <= ny; ++j)
      for (int k = -nz; k <= nz; ++k) {
        const Eigen::Vector3d xi = lc * Eigen::Vector3d(i, j, k);
        const double r = xi.norm();
        if (r == 0 || r > delta) continue;
        const double beta = peri::partial_volume_scale(r, delta, lc / 2);  // LAMMPS' partial volumes
        const Eigen::Vector3d e = xi / r;
        fc.terms.push_back({0, 0, xi, -V * V * pl.c * beta / r * e * e.transpose()});
      }
  std::ostringstream o;
  o << pl.model << " PD lattice, spacing " << lc << ", horizon " << delta << ", c " << pl.c << ", " << fc.terms.size()
    << " bonds per node with LAMMPS' partial volumes";
  fc.description = o.str();
  return fc;
}

}  // namespace cg::dispersion
