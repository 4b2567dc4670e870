// Frequencies from the accumulated trajectory modes: fluctuation estimators and SED peaks.
#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cg/core/error.hpp"
#include "cg/core/progress.hpp"
#include "cg/core/units.hpp"
#include "cg/dispersion/trajectory_modes.hpp"

namespace cg::dispersion {
namespace {
using cplx = std::complex<double>;
using Mat = Eigen::MatrixXcd;
constexpr double kPi = std::numbers::pi;

// Ascending frequencies of one estimate from frame-averaged G and K.
Eigen::VectorXd frequencies(const Mat& G, const Mat& K, const std::string& estimator, double kT, double ftm2v) {
  Eigen::VectorXd lam;
  if (estimator == "modal") {
    Eigen::GeneralizedSelfAdjointEigenSolver<Mat> es(0.5 * (K + K.adjoint()), 0.5 * (G + G.adjoint()));
    if (es.info() != Eigen::Success) throw Error("fluctuation: the displacement covariance is not positive definite");
    lam = es.eigenvalues();
  } else {
    const Mat D = kT * ftm2v * G.inverse();
    Eigen::SelfAdjointEigenSolver<Mat> es(0.5 * (D + D.adjoint()));
    lam = es.eigenvalues();
  }
  return lam.unaryExpr([](double l) { return l >= 0 ? std::sqrt(l) : -std::sqrt(-l); });
}

Curve base_curve(const TrajectoryModes& m, const std::string& kind, const std::string& method) {
  Curve c;
  c.kind = kind;
  c.method = method;
  c.units = m.units;
  c.crystal = m.map.crystal;
  c.crystal.units = m.units;
  c.nbranch = m.map.crystal.nbasis() * static_cast<std::size_t>(m.map.crystal.dimension);
  c.points = m.points;
  c.omega.assign(c.points.size() * c.nbranch, 0.0);
  c.omega_error.assign(c.points.size() * c.nbranch, 0.0);
  c.notes = m.notes;
  return c;
}

// Lorentzian with p = (A, x0, FWHM, B); value and gradient.
double lorentz(double x, const Eigen::Vector4d& p, Eigen::Vector4d* g) {
  const double h = 0.25 * p[2] * p[2], dx = x - p[1], D = dx * dx + h;
  if (g) *g << h / D, p[0] * h * 2 * dx / (D * D), p[0] * dx * dx / (D * D) * 0.5 * p[2], 1.0;
  return p[0] * h / D + p[3];
}
}  // namespace

bool fit_lorentzian(const std::vector<double>& x, const std::vector<double>& y, Eigen::Vector4d& p, double* sigma_x0) {
  const auto n = x.size();
  if (n < 5) return false;
  auto rss = [&](const Eigen::Vector4d& q) {
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += std::pow(y[i] - lorentz(x[i], q, nullptr), 2);
    return s;
  };
  double lambda = 1e-3, r0 = rss(p);
  Eigen::Matrix4d JtJ;
  bool converged = false;
  for (int it = 0; it < 500 && !converged; ++it) {
    JtJ.setZero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero(), gi;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = y[i] - lorentz(x[i], p, &gi);
      JtJ += gi * gi.transpose();
      g += gi * r;
    }
    for (;;) {
      Eigen::Matrix4d A = JtJ;
      A.diagonal() *= 1 + lambda;
      const Eigen::Vector4d step = A.ldlt().solve(g);
      const Eigen::Vector4d q = p + step;
      const double r1 = q[2] > 0 ? rss(q) : std::numeric_limits<double>::infinity();
      if (r1 <= r0) {
        converged = std::abs(r0 - r1) <= 1e-14 * std::max(r0, 1e-300) || step.norm() <= 1e-12 * p.norm();
        p = q;
        r0 = r1;
        lambda = std::max(lambda / 10, 1e-12);
        break;
      }
      lambda *= 10;
      if (lambda > 1e12) return std::isfinite(r0) && p[2] > 0;
    }
  }
  if (sigma_x0) {
    const Eigen::Matrix4d cov = JtJ.inverse() * (r0 / static_cast<double>(n - 4));
    *sigma_x0 = std::sqrt(std::max(cov(1, 1), 0.0));
  }
  return p.allFinite() && p[2] > 0;
}

Curve fluctuation_curve(const TrajectoryModes& m, const std::string& estimator) {
  if (estimator != "modal" && estimator != "fix_phonon")
    throw UsageError("estimator: expected \"modal\" or \"fix_phonon\", got '" + estimator + "'");
  if (m.kT <= 0)
    throw UsageError("fluctuation: no velocities in the trajectory (needed for k_B T and the modal estimator)");
  Curve c = base_curve(m, "fluctuation", estimator);
  const double ftm2v = cg::units(m.units).ftm2v;
  const std::size_t B = m.G.size(), F = m.frames;
  for (std::size_t p = 0; p < m.points.size(); ++p) {
    Mat G = Mat::Zero(m.G[0][p].rows(), m.G[0][p].cols()), K = G;
    for (std::size_t b = 0; b < B; ++b) {
      G += m.G[b][p];
      K += m.K[b][p];
    }
    const Eigen::VectorXd w = frequencies(G / F, K / F, estimator, m.kT, ftm2v);
    // Jackknife over blocks.
    Eigen::VectorXd s2 = Eigen::VectorXd::Zero(w.size());
    for (std::size_t b = 0; B > 1 && b < B; ++b) {
      const double Fb = static_cast<double>(F - m.block_frames[b]);
      const Eigen::VectorXd wj = frequencies((G - m.G[b][p]) / Fb, (K - m.K[b][p]) / Fb, estimator, m.kT, ftm2v);
      s2 += (wj - w).cwiseAbs2();
    }
    for (std::size_t j = 0; j < c.nbranch; ++j) {
      c.omega[p * c.nbranch + j] = w[static_cast<Eigen::Index>(j)];
      c.omega_error[p * c.nbranch + j] =
          B > 1 ? std::sqrt(s2[static_cast<Eigen::Index>(j)] * static_cast<double>(B - 1) / static_cast<double>(B))
                : 0.0;
    }
  }
  c.notes.push_back(
      estimator == "modal"
          ? "modal estimator: <w' w'^H> e = omega^2 <w w^H> e, jackknife errors over " + std::to_string(B) + " blocks"
          : "fix_phonon estimator: Phi(q) = k_B T G^-1(q), jackknife errors over " + std::to_string(B) + " blocks");
  return c;
}

namespace {
// Welch power spectrum of one mode velocity Q'(t) = e^H w'(t): `nseg` Hann segments of M frames,
// each zero-padded to Mp, |FFT|^2 folded onto k = 0 .. Mp/2 (omega >= 0).
class ModeSpectrum {
 public:
  ModeSpectrum(std::size_t M, std::size_t Mp, std::size_t nseg)
      : M_(M), Mp_(Mp), nseg_(nseg), buf_(fftw_alloc_complex(Mp)) {
    plan_ = fftw_plan_dft_1d(static_cast<int>(Mp), buf_, buf_, FFTW_FORWARD, FFTW_ESTIMATE);
  }
  ~ModeSpectrum() {
    fftw_destroy_plan(plan_);
    fftw_free(buf_);
  }
  ModeSpectrum(const ModeSpectrum&) = delete;
  ModeSpectrum& operator=(const ModeSpectrum&) = delete;
  std::vector<double> operator()(const std::vector<cplx>& series, const Eigen::VectorXcd& e) {
    const auto nd = static_cast<std::size_t>(e.size());
    std::vector<double> power(Mp_ / 2 + 1, 0.0);
    for (std::size_t g = 0; g < nseg_; ++g) {
      for (std::size_t t = 0; t < Mp_; ++t) {
        cplx v = 0;
        if (t < M_) {
          const cplx* row = &series[(g * M_ + t) * nd];
          for (std::size_t j = 0; j < nd; ++j) v += std::conj(e[static_cast<Eigen::Index>(j)]) * row[j];
          v *= 0.5 * (1 - std::cos(2 * kPi * static_cast<double>(t) / static_cast<double>(M_)));  // Hann
        }
        buf_[t][0] = v.real();
        buf_[t][1] = v.imag();
      }
      fftw_execute(plan_);
      for (std::size_t k = 0; k <= Mp_ / 2; ++k) {
        power[k] += buf_[k][0] * buf_[k][0] + buf_[k][1] * buf_[k][1];
        if (k > 0 && k < Mp_ - k) power[k] += buf_[Mp_ - k][0] * buf_[Mp_ - k][0] + buf_[Mp_ - k][1] * buf_[Mp_ - k][1];
      }
    }
    return power;
  }

 private:
  std::size_t M_, Mp_, nseg_;
  fftw_complex* buf_;
  fftw_plan plan_ = nullptr;
};

struct Peak {
  double omega = 0, width = 0, sigma = 0;
  bool fitted = false;
};
// The highest peak (k >= 1) fitted by a Lorentzian over the bins above 5% of it (at least
// +-3 resolution bins); dw the padded bin, res = pad dw the resolution [1/T].
Peak fit_peak(const std::vector<double>& power, double dw, double res, std::size_t pad) {
  const auto kstar = static_cast<std::size_t>(std::max_element(power.begin() + 1, power.end()) - power.begin());
  std::size_t lo = kstar, hi = kstar;
  while (lo > 1 && (power[lo - 1] > 0.05 * power[kstar] || kstar - lo < 3 * pad)) --lo;
  while (hi + 1 < power.size() && (power[hi + 1] > 0.05 * power[kstar] || hi - kstar < 3 * pad)) ++hi;
  std::vector<double> x, y;
  for (std::size_t k = lo; k <= hi; ++k) {
    x.push_back(static_cast<double>(k) * dw / res);  // in resolution units
    y.push_back(power[k] / power[kstar]);
  }
  Eigen::Vector4d par(1.0, static_cast<double>(kstar) * dw / res, 1.5, 0.0);
  double sig = 0;
  if (fit_lorentzian(x, y, par, &sig) && par[1] > x.front() && par[1] < x.back())
    return {par[1] * res, par[2] * res, sig * res, true};
  return {static_cast<double>(kstar) * dw, std::numeric_limits<double>::quiet_NaN(), res, false};
}
}  // namespace

Curve sed_curve(const TrajectoryModes& m, const SedOptions& opt) {
  if (m.wdot.empty()) throw Error("sed: internal error: no velocity series");
  const std::size_t F = m.frames, nseg = static_cast<std::size_t>(std::max(1, opt.segments));
  const std::size_t M = F / nseg, pad = static_cast<std::size_t>(std::max(1, opt.padding)), Mp = M * pad;
  if (M < 16)
    throw UsageError("sed.segments: " + std::to_string(nseg) + " segments of " + std::to_string(F) +
                     " frames are too short (< 16 frames)");
  Curve c = base_curve(m, "sed", "spectral energy density");
  c.linewidth.assign(c.omega.size(), 0.0);
  const double dw = 2 * kPi / (static_cast<double>(Mp) * m.sample_dt),
               res = 2 * kPi / (static_cast<double>(M) * m.sample_dt);
  const double nyquist = kPi / m.sample_dt;
  ModeSpectrum spectrum(M, Mp, nseg);
  const std::size_t nd = c.nbranch;
  std::size_t at_resolution = 0, failed = 0;
  double wmax = 0;
  for (std::size_t p = 0; p < m.points.size(); ++p) {
    // Mode directions: the generalized eigenvectors of <w' w'^H> e = omega^2 <w w^H> e (in the
    // harmonic limit the normal modes), normalized; unlike the eigenvectors of G alone they keep
    // modes of different frequency apart when the run is short (G's own eigenvalues are then noisy).
    Mat G = Mat::Zero(static_cast<Eigen::Index>(nd), static_cast<Eigen::Index>(nd)), K = G;
    for (const auto& blk : m.G) G += blk[p];
    for (const auto& blk : m.K) K += blk[p];
    Eigen::GeneralizedSelfAdjointEigenSolver<Mat> es(0.5 * (K + K.adjoint()), 0.5 * (G + G.adjoint()));
    if (es.info() != Eigen::Success) throw Error("sed: the displacement covariance is not positive definite");
    std::vector<Peak> peaks;
    for (std::size_t s = 0; s < nd; ++s) {
      peaks.push_back(fit_peak(spectrum(m.wdot[p], es.eigenvectors().col(static_cast<Eigen::Index>(s)).normalized()),
                               dw, res, pad));
      if (!peaks.back().fitted)
        ++failed;
      else if (peaks.back().width < 2 * res)
        ++at_resolution;
      wmax = std::max(wmax, peaks.back().omega);
    }
    std::sort(peaks.begin(), peaks.end(),
              [](const Peak& a, const Peak& b) { return a.omega < b.omega; });  // ascending bands
    for (std::size_t s = 0; s < nd; ++s) {
      c.omega[p * nd + s] = peaks[s].omega;
      c.linewidth[p * nd + s] = peaks[s].width;
      c.omega_error[p * nd + s] = peaks[s].sigma;
    }
  }
  std::ostringstream o;
  o << "SED: " << nseg << " Hann segment(s) of " << M << " frames (resolution 2 pi/T = " << res << ", Nyquist "
    << nyquist << "), Lorentzian fits; " << at_resolution << " of " << c.omega.size()
    << " linewidths below 2 resolution bins (resolution-limited)";
  if (failed) o << "; " << failed << " fit(s) failed (peak position reported, linewidth NaN)";
  c.notes.push_back(o.str());
  if (wmax > 0.8 * nyquist)
    warn("sed: a peak at " + std::to_string(wmax) + " is near the Nyquist frequency " + std::to_string(nyquist) +
         "; sample the trajectory more often (aliasing)");
  return c;
}

}  // namespace cg::dispersion
