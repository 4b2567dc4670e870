#include "cg/homogenize/weighting.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::homogenize {

namespace {
// The 1D profiles g(a), a = |s| in [0, 1], each of unit integral over [-1, 1].
double tophat(double) { return 0.5; }
double cosine(double a) { return 0.5 * (1 + std::cos(std::numbers::pi * a)); }
double cubic_spline(double a) {
  const double t = 2 * a;
  const double m = t < 1 ? 2.0 / 3 - t * t + 0.5 * t * t * t : (2 - t) * (2 - t) * (2 - t) / 6;
  return 2 * m;
}
double gaussian(double a) {
  const double w = 1.0 / 3;
  const double Z = w * std::sqrt(2 * std::numbers::pi) * std::erf(1 / (w * std::sqrt(2.0)));
  return std::exp(-a * a / (2 * w * w)) / Z;
}
}  // namespace

const Registry<Weighting::Profile>& Weighting::registry() {
  static const Registry<Profile> r(
      "weighting function",
      {
          {"tophat", "g = 1/2: the average over the region", tophat},
          {"cosine", "g = (1 + cos(pi s))/2", cosine},
          {"cubic_spline", "g = 2 M4(2s), the cubic B-spline", cubic_spline},
          {"gaussian", "g = exp(-s^2 / (2/9)) / Z, truncated at |s| = 1 and renormalized", gaussian},
          {"table", "g tabulated on s in [0, 1] (weighting.s, weighting.phi), linear, mirrored", nullptr},
      });
  return r;
}

const std::vector<std::string>& Weighting::kinds() {
  static const std::vector<std::string> k = registry().names();
  return k;
}

Weighting::Weighting(const std::string& kind, std::array<double, 3> R, int dim, std::vector<double> ts,
                     std::vector<double> tg)
    : kind_(kind), R_(R), dim_(dim), ts_(std::move(ts)), tg_(std::move(tg)) {
  try {
    g_ = registry().at(kind).make;
  } catch (const UsageError& e) {
    throw UsageError(std::string("weighting.kind: ") + e.what());
  }
  for (int d = 0; d < dim; ++d)
    if (!(R_[d] > 0) || !std::isfinite(R_[d])) throw UsageError("weighting.region: sizes must be positive");
  if (kind == "table") {
    if (ts_.size() < 2 || ts_.size() != tg_.size())
      throw UsageError("weighting.table: need matching s and phi lists with at least 2 points");
    if (ts_.front() != 0 || ts_.back() != 1)
      throw UsageError("weighting.table: s must run from 0 to 1 (the profile is mirrored to [-1, 0])");
    double integral = 0;
    for (std::size_t i = 0; i < ts_.size(); ++i) {
      if (tg_[i] < 0 || !std::isfinite(tg_[i]))
        throw UsageError("weighting.table: phi must be non-negative and finite");
      if (i > 0) {
        if (!(ts_[i] > ts_[i - 1])) throw UsageError("weighting.table: s must increase");
        integral += 0.5 * (tg_[i] + tg_[i - 1]) * (ts_[i] - ts_[i - 1]);
      }
    }
    integral *= 2;  // mirrored
    if (std::abs(integral - 1) > 1e-6) {
      std::ostringstream o;
      o.precision(10);
      o << "weighting.table: the profile integrates to " << integral
        << " over [-1, 1], not 1 (a weighting function must "
        << "have unit integral)";
      throw UsageError(o.str());
    }
  }
}

double Weighting::profile(double s) const {
  const double a = std::abs(s);
  if (a > 1) return 0;
  if (g_ != nullptr) return g_(a);
  // table
  const auto it = std::upper_bound(ts_.begin(), ts_.end(), a);
  if (it == ts_.end()) return tg_.back();
  const auto i = static_cast<std::size_t>(it - ts_.begin());
  const double t = (a - ts_[i - 1]) / (ts_[i] - ts_[i - 1]);
  return (1 - t) * tg_[i - 1] + t * tg_[i];
}

double Weighting::value(const std::array<double, 3>& q) const {
  double v = 1;
  for (int d = 0; d < dim_; ++d) v *= profile(q[d] / R_[d]) / R_[d];
  return v;
}

std::string Weighting::describe() const {
  std::ostringstream o;
  o << kind_ << " over half-widths";
  for (int d = 0; d < dim_; ++d) o << ' ' << R_[d];
  return o.str();
}

}  // namespace cg::homogenize
