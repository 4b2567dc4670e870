#include "cg/rescale/rescale.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/units.hpp"

namespace cg::rescale {

using body::Body;

namespace {
// Linear force-constant bonds (EAM, tdep): bond I -> J at zeta with f0, C is the term
// xi = zeta, g = V_J f0, K = V_J C; E_eps maps it to xi' = zeta/eps, g' = eps g, K' = eps^2 K,
// re-split onto the grid (moments 0-2 kept: the linearized energy of every homogeneous
// deformation is unchanged).
void rescale_linear_bonds(const Body& in, double eps, Body& out) {
  body::grid_bonds_from_terms(out, body::grid_of(in), [&](std::size_t I, std::vector<body::LinearTerm>& list) {
    for (auto e = static_cast<std::size_t>(in.offsets[I]); e < static_cast<std::size_t>(in.offsets[I + 1]); ++e) {
      const double VJ = in.volume[static_cast<std::size_t>(in.partner[e])];
      body::LinearTerm t;
      t.xi = Eigen::Vector3d(in.zeta[3 * e], in.zeta[3 * e + 1], in.zeta[3 * e + 2]) / eps;
      t.g = eps * VJ * Eigen::Vector3d(in.f0[3 * e], in.f0[3 * e + 1], in.f0[3 * e + 2]);
      t.K = eps * eps * VJ * Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(&in.C[9 * e]);
      list.push_back(t);
    }
  });
}
}  // namespace

body::Body rescale_body(const Body& in, const RescaleOptions& opt) {
  const double dp = opt.horizon;
  if (!(dp > 0) || !std::isfinite(dp)) throw UsageError("horizon: the new horizon must be positive");
  if (in.grid_shape[0] <= 0)
    throw UsageError(
        "cg-rescale: the body is " + in.kind +
        " (nodes at atoms); rescaling moves bonds off the nodes, so run cg-homogenize first to put it on a grid");
  for (int d = 0; d < in.dimension; ++d)
    if (dp < in.grid_spacing[d] * (1 - 1e-12))
      throw UsageError("horizon: new horizon " + std::to_string(dp) + " is smaller than the node spacing " +
                       std::to_string(in.grid_spacing[d]) + ": no bond would reach a neighbouring node");
  const double eps = in.horizon / dp;
  Body out = in;
  for (auto& f : out.family) {
    f.xi /= eps;
    f.scale *= eps;
  }
  if (in.embedded)
    rescale_linear_bonds(in, eps, out);
  else
    body::grid_bonds_from_family(out, body::grid_of(in), opt.quadrature);
  out.horizon = dp;
  out.kind = "rescaled";
  std::ostringstream h;
  h << "cg-rescale: horizon " << in.horizon << " -> " << dp << " (eps = " << eps << "), " << out.nbonds() << " bonds";
  out.history.push_back(h.str());
  return out;
}

PdParameters pd_parameters(const Body& b, double G0, double area) {
  PdParameters p;
  p.dimension = b.dimension;
  p.horizon = b.horizon;
  p.G0 = G0;
  p.density = b.total_mass() / b.total_volume();
  const Eigen::Matrix<double, 9, 9> c = body::elastic_tensor(b);
  auto cs = [&](int i, int j, int k, int l) {
    return 0.25 *
           (c(3 * i + j, 3 * k + l) + c(3 * j + i, 3 * k + l) + c(3 * i + j, 3 * l + k) + c(3 * j + i, 3 * l + k));
  };
  const double d = b.horizon;
  const double mvv2e = units(b.units).mvv2e;
  if (b.dimension == 1) {
    p.EA = c(0, 0);
    p.E = p.EA / area;
    p.pmb_c = 2 * p.E / (area * d * d);
    if (G0 > 0) p.s0 = std::sqrt(3 * G0 / (p.E * d));
    p.sound_longitudinal = std::sqrt(p.EA / p.density / mvv2e);
    return p;
  }
  p.C11 = (cs(0, 0, 0, 0) + cs(1, 1, 1, 1) + cs(2, 2, 2, 2)) / 3;
  p.C12 = (cs(0, 0, 1, 1) + cs(0, 0, 2, 2) + cs(1, 1, 2, 2)) / 3;
  p.C44 = (cs(1, 2, 1, 2) + cs(0, 2, 0, 2) + cs(0, 1, 0, 1)) / 3;
  p.K = (p.C11 + 2 * p.C12) / 3;
  p.G = (p.C11 - p.C12 + 3 * p.C44) / 5;
  p.pmb_c = 18 * p.K / (std::numbers::pi * d * d * d * d);
  if (G0 > 0) p.s0 = std::sqrt(5 * G0 / (9 * p.K * d));
  p.sound_longitudinal = std::sqrt(cs(0, 0, 0, 0) / p.density / mvv2e);
  return p;
}

std::string PdParameters::text() const {
  std::ostringstream o;
  o.precision(12);
  o << "dimension = " << dimension << "\nhorizon = " << horizon << "\ndensity = " << density << "\n";
  if (dimension == 1) {
    o << "EA = " << EA << "\nE = " << E << "\n";
  } else {
    o << "C11 = " << C11 << "\nC12 = " << C12 << "\nC44 = " << C44 << "\nK = " << K << "\nG = " << G << "\n";
    o << "lps_K = " << K << "\nlps_G = " << G << "\n";
  }
  o << "pmb_c = " << pmb_c << "\n";
  if (G0 > 0) o << "G0 = " << G0 << "\ns0 = " << s0 << "\n";
  o << "sound_speed_longitudinal_x = " << sound_longitudinal << "\n";
  return o.str();
}

double family_omega2_1d(const Body& b, std::size_t I, double kappa, int quadrature) {
  body::BondEvaluator ev(b.potential, quadrature);
  double s = 0;
  for (auto f = static_cast<std::size_t>(b.family_offsets[I]); f < static_cast<std::size_t>(b.family_offsets[I + 1]);
       ++f) {
    const auto& fb = b.family[f];
    Eigen::Vector3d g;
    Eigen::Matrix3d K;
    ev.energy(fb, fb.xi, &g, &K);
    s += fb.weight * K(0, 0) * (1 - std::cos(kappa * fb.xi[0]));
  }
  return s / (b.mass[I] / b.volume[I]);
}

}  // namespace cg::rescale
