#include "cg/density/kernel.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"

namespace cg::density {

const Registry<KernelType>& registered_kernels() {
  using T = KernelType;
  static const Registry<KernelType> k(
      "kernel",
      {
          {"step", "[radius] uniform sphere, 1/V for r < R", T::step},
          {"cubic_sphere", "[radius] 5(1-3s^2+2s^3)/V, s = |x|/R", T::cubic_sphere},
          {"quartic_sphere", "[radius] 35/8 (1-s^2)^2/V", T::quartic_sphere},
          {"cubic_cylinder",
           "[radius, length (Lz, default box lz)] 10/3 (1-3s^2+2s^3)/V, s = sqrt(x^2+y^2)/R, |z| < Lz/2",
           T::cubic_cylinder},
          {"quartic_cylinder", "[radius, length] 3(1-s^2)^2/V", T::quartic_cylinder},
          {"cubic_bar", "[radius, lengths = [Ly, Lz] (default box)] 2(1-3s^2+2s^3)/V, s = |x|/R, |y|<Ly/2, |z|<Lz/2",
           T::cubic_bar},
          {"quartic_bar", "[radius, lengths] 15/8 (1-s^2)^2/V", T::quartic_bar},
          {"cell", "[half_widths = [hx, hy, hz] (default half the box)] 1/V on [-h, h) in each direction", T::cell},
          {"gaussian", "[radius (truncation), sigma (default radius/3)] exp(-r^2/2 sigma^2)/Z on r < R, renormalized",
           T::gaussian},
      });
  return k;
}

std::string list_kernels_text() { return registered_kernels().list(); }

KernelType kernel_type(const std::string& n) { return registered_kernels().at(n).make; }

std::string kernel_name(KernelType t) {
  for (const auto& k : registered_kernels())
    if (k.make == t) return k.name;
  return "?";
}

namespace {
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.resize(n);
  w.resize(n);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1, p1 = z;
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    x[i] = 0.5 * (1 - z);
    w[i] = 1.0 / ((1 - z * z) * dp * dp);  // (2/((1-z^2)p'^2)) / 2 for [0,1]
  }
}
// λ range with lo <= p - λ q < hi, intersected into [l0, l1].
inline void slab(double p, double q, double lo, double hi, double& l0, double& l1) {
  if (q == 0) {
    if (!(p >= lo && p < hi)) l1 = -1;  // empty
    return;
  }
  double a = (p - hi) / q, b = (p - lo) / q;
  if (a > b) std::swap(a, b);
  l0 = std::max(l0, a);
  l1 = std::min(l1, b);
}
// λ range with |y - λ d|^2 < R^2 (components given), intersected.
inline void ball(double yy, double yd, double dd, double R2, double& l0, double& l1) {
  const double c = yy - R2;
  if (dd == 0) {
    if (!(c < 0)) l1 = -1;
    return;
  }
  const double disc = yd * yd - dd * c;
  if (!(disc > 0)) {
    l1 = -1;
    return;
  }
  const double sq = std::sqrt(disc);
  l0 = std::max(l0, (yd - sq) / dd);
  l1 = std::min(l1, (yd + sq) / dd);
}
}  // namespace

Kernel::Kernel(KernelType t, double radius, std::array<double, 3> lengths, double sigma, int quadrature)
    : type_(t), R_(radius), sigma_(sigma), L_(lengths) {
  using std::numbers::pi;
  const double R = R_;
  if (t != KernelType::cell && !(R > 0)) throw UsageError("kernel: radius must be > 0");
  switch (t) {
    case KernelType::step:
    case KernelType::cubic_sphere:
    case KernelType::quartic_sphere:
      V_ = 4.0 / 3.0 * pi * R * R * R;
      break;
    case KernelType::cubic_cylinder:
    case KernelType::quartic_cylinder:
      if (!(L_[0] > 0)) throw UsageError("kernel: cylinder length must be > 0");
      V_ = pi * R * R * L_[0];
      break;
    case KernelType::cubic_bar:
    case KernelType::quartic_bar:
      if (!(L_[0] > 0 && L_[1] > 0)) throw UsageError("kernel: bar lengths must be > 0");
      V_ = 2 * R * L_[0] * L_[1];
      break;
    case KernelType::cell:
      if (!(L_[0] > 0 && L_[1] > 0 && L_[2] > 0)) throw UsageError("kernel: cell half widths must be > 0");
      V_ = 8 * L_[0] * L_[1] * L_[2];
      R_ = std::max({L_[0], L_[1], L_[2]});
      break;
    case KernelType::gaussian: {
      if (!(sigma_ > 0)) sigma_ = R / 3;
      const double u = R / (std::sqrt(2.0) * sigma_);
      V_ = std::pow(2 * pi * sigma_ * sigma_, 1.5) *
           (std::erf(u) - std::sqrt(2 / pi) * (R / sigma_) * std::exp(-R * R / (2 * sigma_ * sigma_)));
      break;
    }
  }
  if (quadrature < 1 || quadrature > 64) throw UsageError("kernel: quadrature must be in [1, 64]");
  // Quartic profiles are degree-4 polynomials in λ along a bond: 3 Gauss–Legendre points are exact.
  if (t == KernelType::quartic_sphere || t == KernelType::quartic_cylinder || t == KernelType::quartic_bar)
    quadrature = 3;
  gauss_legendre(quadrature, gl_x_, gl_w_);
}

double Kernel::default_radius(const Eigen::Matrix3d& h, const std::array<bool, 3>& periodic, std::size_t atoms,
                              int dimension) {
  const int d = std::clamp(dimension, 1, 3);
  double measure = 1;
  for (int k = 0; k < d; ++k) measure *= h(k, k);  // upper-triangular box: the diagonal's product
  double R = 1.5 * std::pow(measure / static_cast<double>(std::max<std::size_t>(atoms, 1)), 1.0 / d);
  // The narrowest width of the box across each periodic direction (the distance between the
  // opposite faces): |det h| / |cross of the other two edges|.
  const double V = std::abs(h.determinant());
  for (int k = 0; k < 3; ++k)
    if (periodic[static_cast<std::size_t>(k)] && k < d) {
      const Eigen::Vector3d c = h.col((k + 1) % 3).cross(h.col((k + 2) % 3));
      R = std::min(R, (1 - 1e-9) * 0.5 * V / c.norm());
    }
  return R;
}

Kernel Kernel::from_config(const Config& cfg, const std::string& p, const std::array<double, 3>& box,
                           double default_radius) {
  const std::string tname = cfg.get_string(p + "type", "quartic_sphere");
  KernelType t;
  try {
    t = kernel_type(tname);
  } catch (const UsageError& e) {
    cfg.fail(p + "type", e.what());
  }
  double R = 0, sigma = 0;
  std::array<double, 3> L{0, 0, 0};
  if (t != KernelType::cell)
    R = default_radius > 0 ? cfg.get_double(p + "radius", default_radius, Range::positive())
                           : cfg.get_double(p + "radius", Range::positive());
  const int q = static_cast<int>(cfg.get_int(p + "quadrature", 8, Range::between(1, 64)));
  switch (t) {
    case KernelType::cubic_cylinder:
    case KernelType::quartic_cylinder:
      L[0] = cfg.get_double(p + "length", box[2], Range::positive());
      break;
    case KernelType::cubic_bar:
    case KernelType::quartic_bar: {
      if (cfg.has(p + "lengths")) {
        auto v = cfg.get_doubles(p + "lengths", Range::positive());
        if (v.size() != 2) cfg.fail(p + "lengths", "expected [Ly, Lz]");
        L = {v[0], v[1], 0};
      } else {
        L = {box[1], box[2], 0};
      }
      break;
    }
    case KernelType::cell: {
      if (cfg.has(p + "half_widths")) {
        auto v = cfg.get_doubles(p + "half_widths", Range::positive());
        if (v.size() != 3) cfg.fail(p + "half_widths", "expected [hx, hy, hz]");
        L = {v[0], v[1], v[2]};
      } else {
        L = {box[0] / 2, box[1] / 2, box[2] / 2};
      }
      break;
    }
    case KernelType::gaussian:
      sigma = cfg.get_double(p + "sigma", R / 3, Range::positive());
      break;
    default:
      break;
  }
  return Kernel(t, R, L, sigma, q);
}

std::string Kernel::name() const { return kernel_name(type_); }

double Kernel::profile(double s) const {
  if (!(s < 1.0)) return 0.0;
  const double s2 = s * s;
  switch (type_) {
    case KernelType::step:
      return 1.0 / V_;
    case KernelType::cubic_sphere:
      return 5 * (1 - 3 * s2 + 2 * s2 * s) / V_;
    case KernelType::quartic_sphere:
      return 35.0 / 8.0 * (1 - s2) * (1 - s2) / V_;
    case KernelType::cubic_cylinder:
      return 10.0 / 3.0 * (1 - 3 * s2 + 2 * s2 * s) / V_;
    case KernelType::quartic_cylinder:
      return 3 * (1 - s2) * (1 - s2) / V_;
    case KernelType::cubic_bar:
      return 2 * (1 - 3 * s2 + 2 * s2 * s) / V_;
    case KernelType::quartic_bar:
      return 15.0 / 8.0 * (1 - s2) * (1 - s2) / V_;
    case KernelType::cell:
      return 1.0 / V_;
    case KernelType::gaussian: {
      const double r = s * R_;
      return std::exp(-r * r / (2 * sigma_ * sigma_)) / V_;
    }
  }
  return 0;
}

double Kernel::operator()(const Eigen::Vector3d& x) const {
  switch (type_) {
    case KernelType::step:
    case KernelType::cubic_sphere:
    case KernelType::quartic_sphere:
    case KernelType::gaussian:
      return profile(x.norm() / R_);
    case KernelType::cubic_cylinder:
    case KernelType::quartic_cylinder:
      if (!(x[2] >= -L_[0] / 2 && x[2] < L_[0] / 2)) return 0;
      return profile(std::hypot(x[0], x[1]) / R_);
    case KernelType::cubic_bar:
    case KernelType::quartic_bar:
      if (!(x[1] >= -L_[0] / 2 && x[1] < L_[0] / 2 && x[2] >= -L_[1] / 2 && x[2] < L_[1] / 2)) return 0;
      return profile(std::abs(x[0]) / R_);
    case KernelType::cell:
      for (int k = 0; k < 3; ++k)
        if (!(x[k] >= -L_[k] && x[k] < L_[k])) return 0;
      return 1.0 / V_;
  }
  return 0;
}

Eigen::Vector3d Kernel::half_extent() const {
  switch (type_) {
    case KernelType::cubic_cylinder:
    case KernelType::quartic_cylinder:
      return {R_, R_, L_[0] / 2};
    case KernelType::cubic_bar:
    case KernelType::quartic_bar:
      return {R_, L_[0] / 2, L_[1] / 2};
    case KernelType::cell:
      return {L_[0], L_[1], L_[2]};
    default:
      return {R_, R_, R_};
  }
}

bool Kernel::lambda_interval(const Eigen::Vector3d& y, const Eigen::Vector3d& d, double& l0, double& l1) const {
  l0 = 0;
  l1 = 1;
  switch (type_) {
    case KernelType::step:
    case KernelType::cubic_sphere:
    case KernelType::quartic_sphere:
    case KernelType::gaussian:
      ball(y.squaredNorm(), y.dot(d), d.squaredNorm(), R_ * R_, l0, l1);
      break;
    case KernelType::cubic_cylinder:
    case KernelType::quartic_cylinder:
      ball(y[0] * y[0] + y[1] * y[1], y[0] * d[0] + y[1] * d[1], d[0] * d[0] + d[1] * d[1], R_ * R_, l0, l1);
      slab(y[2], d[2], -L_[0] / 2, L_[0] / 2, l0, l1);
      break;
    case KernelType::cubic_bar:
    case KernelType::quartic_bar:
      slab(y[0], d[0], -R_, R_, l0, l1);
      slab(y[1], d[1], -L_[0] / 2, L_[0] / 2, l0, l1);
      slab(y[2], d[2], -L_[1] / 2, L_[1] / 2, l0, l1);
      break;
    case KernelType::cell:
      for (int k = 0; k < 3; ++k) slab(y[k], d[k], -L_[k], L_[k], l0, l1);
      break;
  }
  return l1 > l0;
}

double Kernel::bond(const Eigen::Vector3d& y, const Eigen::Vector3d& d) const {
  double l0, l1;
  if (!lambda_interval(y, d, l0, l1)) return 0.0;
  const double len = l1 - l0;
  if (exact_bond()) return len / V_;
  double sum = 0;
  for (std::size_t k = 0; k < gl_x_.size(); ++k) sum += gl_w_[k] * (*this)(y - (l0 + len * gl_x_[k]) * d);
  return len * sum;
}

void Kernel::check_fits(const Eigen::Matrix3d& h, const std::array<bool, 3>& periodic, const std::string& where) const {
  const double V = std::abs(h.determinant());
  const char* axis = "xyz";
  auto fail = [&](const std::string& what) { throw UsageError(where + ": " + what); };
  for (int k = 0; k < 3; ++k) {
    if (!periodic[k]) continue;
    const double w = V / h.col((k + 1) % 3).cross(h.col((k + 2) % 3)).norm();  // perpendicular width
    const double len = h(k, k);
    auto msg = [&](const std::string& what, double v, double lim) {
      std::ostringstream o;
      o << what << " " << v << " exceeds " << lim << " (half the periodic box width along " << axis[k]
        << "): the kernel would overlap its own periodic image";
      return o.str();
    };
    switch (type_) {
      case KernelType::step:
      case KernelType::cubic_sphere:
      case KernelType::quartic_sphere:
      case KernelType::gaussian:
        if (R_ > w / 2 * (1 + 1e-12)) fail(msg("kernel radius", R_, w / 2));
        break;
      case KernelType::cubic_cylinder:
      case KernelType::quartic_cylinder:
        if (k < 2 && R_ > w / 2 * (1 + 1e-12)) fail(msg("kernel radius", R_, w / 2));
        if (k == 2 && L_[0] > len * (1 + 1e-12)) fail("cylinder length exceeds the periodic box length along z");
        break;
      case KernelType::cubic_bar:
      case KernelType::quartic_bar:
        if (k == 0 && R_ > w / 2 * (1 + 1e-12)) fail(msg("kernel radius", R_, w / 2));
        if (k > 0 && L_[k - 1] > len * (1 + 1e-12)) fail("bar length exceeds the periodic box length");
        break;
      case KernelType::cell:
        if (L_[k] > len / 2 * (1 + 1e-12)) fail(msg("cell half width", L_[k], len / 2));
        break;
    }
  }
}

std::string Kernel::describe() const {
  std::ostringstream o;
  o.precision(17);
  o << "type = \"" << name() << "\"\n";
  if (type_ != KernelType::cell) o << "radius = " << R_ << "\n";
  if (type_ == KernelType::cubic_cylinder || type_ == KernelType::quartic_cylinder) o << "length = " << L_[0] << "\n";
  if (type_ == KernelType::cubic_bar || type_ == KernelType::quartic_bar)
    o << "lengths = [" << L_[0] << ", " << L_[1] << "]\n";
  if (type_ == KernelType::cell) o << "half_widths = [" << L_[0] << ", " << L_[1] << ", " << L_[2] << "]\n";
  if (type_ == KernelType::gaussian) o << "sigma = " << sigma_ << "\n";
  o << "quadrature = " << gl_x_.size() << "\n";
  return o.str();
}

}  // namespace cg::density
