// Included by kernels_generic.cpp and kernels_avx2.cpp inside namespace cg::pd::kernels::CG_PD_ISA
// (distinct namespaces, so the two instantiations never mix). Math: see cg/pd/model.hpp.
constexpr double kNearZero = 2.2204e-16;  // LAMMPS PERI's NEAR_ZERO (dr below it is set to 0)

inline double influence(bool inverse, double r0) { return inverse ? 1.0 / r0 : 1.0; }

// ---- bond functors: force per unit V_i V_j (f(s), force/length^6) and micropotential w/(V_i V_j) ----
struct PmbBond {
  double c;
  double force(std::size_t, double s, double) const { return c * s; }
  double energy(std::size_t, double s, double r0) const { return 0.5 * c * s * s * r0; }
};

struct PerBondPmb {
  const double* c;
  double force(std::size_t k, double s, double) const { return c[k] * s; }
  double energy(std::size_t k, double s, double r0) const { return 0.5 * c[k] * s * s * r0; }
};

struct TableBond {
  const std::vector<std::vector<double>>* s;
  const std::vector<std::vector<double>>* f;
  const std::vector<std::vector<double>>* w;  // cumulative integral of f ds
  const std::int32_t* family;                 // may be null
  explicit TableBond(const TableData& t) : s(t.s), f(t.f), w(t.w), family(t.family) {}
  std::size_t seg(const std::vector<double>& ss, double x) const {
    auto it = std::upper_bound(ss.begin(), ss.end(), x);
    std::size_t q = static_cast<std::size_t>(it - ss.begin());
    return std::clamp<std::size_t>(q, 1, ss.size() - 1) - 1;
  }
  double force(std::size_t k, double x, double) const {
    const std::size_t fam = family ? static_cast<std::size_t>(family[k]) : 0;
    const auto& ss = (*s)[fam];
    const auto& ff = (*f)[fam];
    const std::size_t q = seg(ss, x);
    const double t = (x - ss[q]) / (ss[q + 1] - ss[q]);
    return ff[q] + t * (ff[q + 1] - ff[q]);
  }
  double energy(std::size_t k, double x, double r0) const {
    const std::size_t fam = family ? static_cast<std::size_t>(family[k]) : 0;
    const auto& ss = (*s)[fam];
    const auto& ff = (*f)[fam];
    const auto& ww = (*w)[fam];
    const std::size_t q = seg(ss, x);
    const double h = x - ss[q];
    const double slope = (ff[q + 1] - ff[q]) / (ss[q + 1] - ss[q]);
    return r0 * (ww[q] + ff[q] * h + 0.5 * slope * h * h);
  }
};

// Scratch per thread for the stretches of one node's bonds (grows, never shrinks: no per-step allocation).
inline double* stretch_scratch(std::size_t len) {
  thread_local std::vector<double> buf;
  if (buf.size() < len) buf.resize(len + 64);
  return buf.data();
}

struct RowArgs {
  const double* x;
  const double* vol;
  const std::int32_t* partner;
  const double* r0v;
  const std::uint8_t* broken;
  double delta, half_lc, pa, pb;
  Periodicity per;
  // LPS
  const double* theta = nullptr;
  const double* m = nullptr;
  double a1 = 0, G = 0;
  bool inverse = true;
};

struct RowSums {
  double fx = 0, fy = 0, fz = 0, e = 0, smin = 0;
  double w[6] = {0, 0, 0, 0, 0, 0};
};

// One node's row of bonds, branch-free and vectorized (noinline: OpenMP outlines the parallel
// loop into a function without this file's optimize flags; this one keeps them).
template <class F, bool Energy, bool Periodic>
__attribute__((noinline)) RowSums bond_row(const F& fn, const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1,
                                           double* __restrict sb) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner;
  const double* __restrict r0v = a.r0v;
  const std::uint8_t* __restrict broken = a.broken;
  const double delta = a.delta, half_lc = a.half_lc, pa = a.pa, pb = a.pb;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const double vi = vol[i];
  const F f = fn;
  double fx = 0, fy = 0, fz = 0, e = 0, smin = inf;
  double w0 = 0, w1 = 0, w2 = 0, w3 = 0, w4 = 0, w5 = 0;
  if constexpr (!Energy) {
    // Plain loop: vectorized by the compiler (reassociation allowed for this file only).
    for (std::int64_t k = k0; k < k1; ++k) {
      const std::int64_t j = partner[k];
      double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
      if constexpr (Periodic) a.per.apply(dx, dy, dz);
      const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
      const double r0 = r0v[k];
      double dr = r - r0;
      dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
      const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
      const double s = dr / r0;
      const double rk = (f.force(static_cast<std::size_t>(k), s, r0) * vol[j]) * beta;
      const double alive = 1.0 - static_cast<double>(broken[k]);
      const double fb = -(rk / r) * alive;
      fx += dx * fb;
      fy += dy * fb;
      fz += dz * fb;
      sb[k - k0] = alive != 0.0 ? s : inf;
    }
    for (std::int64_t k = k0; k < k1; ++k) smin = std::min(smin, sb[k - k0]);
  } else {
  for (std::int64_t k = k0; k < k1; ++k) {
    const std::int64_t j = partner[k];
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if constexpr (Periodic) a.per.apply(dx, dy, dz);
    const double rsq = dx * dx + dy * dy + dz * dz;
    const double r = std::sqrt(rsq);
    const double r0 = r0v[k];
    double dr = r - r0;
    dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
    const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
    const double s = dr / r0;
    const double rk = (fn.force(static_cast<std::size_t>(k), s, r0) * vol[j]) * beta;
    const bool alive = broken[k] == 0;
    const double fb = alive ? -(rk / r) : 0.0;
    fx += dx * fb;
    fy += dy * fb;
    fz += dz * fb;
    if constexpr (Energy) {
      e += alive ? 0.5 * fn.energy(static_cast<std::size_t>(k), s, r0) * vol[j] * beta : 0.0;
      const double w = 0.5 * vi * fb;
      w0 += w * dx * dx; w1 += w * dy * dy; w2 += w * dz * dz;
      w3 += w * dx * dy; w4 += w * dx * dz; w5 += w * dy * dz;
    }
    const double sk = alive ? s : inf;
    sb[k - k0] = sk;
    smin = std::min(smin, sk);
  }
  }
  RowSums r;
  r.fx = fx; r.fy = fy; r.fz = fz; r.e = e; r.smin = smin;
  r.w[0] = w0; r.w[1] = w1; r.w[2] = w2; r.w[3] = w3; r.w[4] = w4; r.w[5] = w5;
  return r;
}

// Failure bookkeeping on the stored stretches of row i (LAMMPS: break when s > min(s0_i, s0_j)).
inline void break_row(const Failure& fail, const ForceInput& in, std::uint8_t* broken, const std::int32_t* partner,
                      std::size_t i, std::int64_t k0, std::int64_t k1, const double* sb) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (!std::isfinite(fail.s00) || in.no_fail[i] != 0) return;
  const double s0i = in.s0[i];
  // Fast path: no bond of the row can break when its largest stretch is below every threshold.
  double smax = -inf;
  for (std::int64_t k = k0; k < k1; ++k) {
    const double sk = sb[k - k0];
    smax = std::max(smax, sk < inf ? sk : -inf);
  }
  if (smax <= std::min(s0i, in.s0_min)) return;
  for (std::int64_t k = k0; k < k1; ++k) {
    const double sk = sb[k - k0];
    if (sk == inf) continue;
    const auto j = static_cast<std::size_t>(partner[k]);
    if (sk > std::min(s0i, in.s0[j]) && in.no_fail[j] == 0) broken[k] = 1;
  }
}

inline RowArgs row_args(const Bonds& bonds, const ForceInput& in, double delta) {
  RowArgs a{in.x, in.vol, bonds.partner.data(), bonds.r0.data(), bonds.broken.data(), delta, in.half_lc,
            -1.0 / (2 * in.half_lc), 1.0 + ((delta - in.half_lc) / (2 * in.half_lc)), in.per};
  return a;
}

// The generic bond loop: LAMMPS peri/pmb's arithmetic, directed and race-free (node i gathers
// from its own row): forces first (vectorized, broken bonds masked), then failure bookkeeping.
template <class F, bool Energy, bool Periodic>
void bond_loop(const F& fn, double delta, const Failure& fail, Bonds& bonds, const ForceInput& in, ForceOutput& out) {
  const RowArgs a = row_args(bonds, in, delta);
  const std::int64_t* off = bonds.offsets.data();
  std::uint8_t* broken = bonds.broken.data();
  constexpr double inf = std::numeric_limits<double>::infinity();
  double v0 = 0, v1 = 0, v2 = 0, v3 = 0, v4 = 0, v5 = 0;
  const auto n = static_cast<std::int64_t>(in.n);
#pragma omp parallel for schedule(static) reduction(+ : v0, v1, v2, v3, v4, v5) if (static_cast<std::size_t>(n) >= kOmpMinNodes)
  for (std::int64_t ii = 0; ii < n; ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    const std::int64_t k0 = off[i], k1 = off[i + 1];
    double* sb = stretch_scratch(static_cast<std::size_t>(k1 - k0));
    const RowSums r = bond_row<F, Energy, Periodic>(fn, a, i, k0, k1, sb);
    v0 += r.w[0]; v1 += r.w[1]; v2 += r.w[2]; v3 += r.w[3]; v4 += r.w[4]; v5 += r.w[5];
    out.f[3 * i] += r.fx;
    out.f[3 * i + 1] += r.fy;
    out.f[3 * i + 2] += r.fz;
    // s0 for the next step: max over unbroken bonds of (s00 - alpha s) = s00 - alpha min(s).
    out.s0_new[i] = r.smin < inf ? fail.s00 - fail.alpha * r.smin : DBL_MAX;
    if constexpr (Energy) out.energy[i] += r.e;
    break_row(fail, in, broken, a.partner, i, k0, k1, sb);
  }
  out.virial[0] += v0; out.virial[1] += v1; out.virial[2] += v2;
  out.virial[3] += v3; out.virial[4] += v4; out.virial[5] += v5;
}

template <class F>
void dispatch(const F& fn, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out) {
  const bool e = out.energy != nullptr;
  if (in.per.any) {
    if (e) bond_loop<F, true, true>(fn, delta, fail, b, in, out);
    else bond_loop<F, false, true>(fn, delta, fail, b, in, out);
  } else {
    if (e) bond_loop<F, true, false>(fn, delta, fail, b, in, out);
    else bond_loop<F, false, false>(fn, delta, fail, b, in, out);
  }
}



template <bool Periodic>
__attribute__((noinline)) double lps_theta_row(const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1) {
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner;
  const double* __restrict r0v = a.r0v;
  const std::uint8_t* __restrict broken = a.broken;
  const double delta = a.delta, half_lc = a.half_lc, pa = a.pa, pb = a.pb;
  const bool inv = a.inverse;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  double th = 0;
  for (std::int64_t k = k0; k < k1; ++k) {
    const std::int64_t j = partner[k];
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if constexpr (Periodic) a.per.apply(dx, dy, dz);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double r0 = r0v[k];
    double dr = r - r0;
    dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
    const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
    const double t = influence(inv, r0) * r0 * dr * vol[j] * beta;
    th += t * (1.0 - static_cast<double>(broken[k]));
  }
  return th;
}

template <bool Energy, bool Periodic>
__attribute__((noinline)) RowSums lps_force_row(const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1,
                                                double* __restrict sb) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner;
  const double* __restrict r0v = a.r0v;
  const std::uint8_t* __restrict broken = a.broken;
  const double* __restrict theta = a.theta;
  const double* __restrict m = a.m;
  const double delta = a.delta, half_lc = a.half_lc, pa = a.pa, pb = a.pb, a1 = a.a1, G = a.G;
  const bool inv = a.inverse;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const double thi = theta[i], mi = m[i], vi = vol[i];
  double fx = 0, fy = 0, fz = 0, e = 0, smin = inf;
  double w0 = 0, w1 = 0, w2 = 0, w3 = 0, w4 = 0, w5 = 0;
  if constexpr (!Energy) {
    for (std::int64_t k = k0; k < k1; ++k) {
      const std::int64_t j = partner[k];
      double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
      if constexpr (Periodic) a.per.apply(dx, dy, dz);
      const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
      const double r0 = r0v[k];
      double dr = r - r0;
      dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
      const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
      const double om = influence(inv, r0);
      double rk = a1 * vol[j] * beta * ((om * thi / mi) + (om * theta[j] / m[j])) * r0;
      rk += 15.0 * (G * vol[j] * beta) * ((om / mi) + (om / m[j])) * dr;
      const double alive = 1.0 - static_cast<double>(broken[k]);
      const double fb = -(rk / r) * alive;
      fx += dx * fb; fy += dy * fb; fz += dz * fb;
      sb[k - k0] = alive != 0.0 ? dr / r0 : inf;
    }
    for (std::int64_t k = k0; k < k1; ++k) smin = std::min(smin, sb[k - k0]);
  } else {
  for (std::int64_t k = k0; k < k1; ++k) {
    const std::int64_t j = partner[k];
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if constexpr (Periodic) a.per.apply(dx, dy, dz);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double r0 = r0v[k];
    double dr = r - r0;
    dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
    const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
    const double om = influence(inv, r0);
    double rk = a1 * vol[j] * beta * ((om * thi / mi) + (om * theta[j] / m[j])) * r0;
    rk += 15.0 * (G * vol[j] * beta) * ((om / mi) + (om / m[j])) * dr;
    const bool alive = broken[k] == 0;
    const double fb = alive ? -(rk / r) : 0.0;
    fx += dx * fb; fy += dy * fb; fz += dz * fb;
    if constexpr (Energy) {
      const double ed = dr - (thi * r0 / 3.0);
      e += alive ? 0.5 * 15.0 * (G / mi) * om * (ed * ed) * vol[j] * beta : 0.0;
      const double w = 0.5 * vi * fb;
      w0 += w * dx * dx; w1 += w * dy * dy; w2 += w * dz * dz;
      w3 += w * dx * dy; w4 += w * dx * dz; w5 += w * dy * dz;
    }
    const double sk = alive ? dr / r0 : inf;
    sb[k - k0] = sk;
    smin = std::min(smin, sk);
  }
  }
  RowSums r;
  r.fx = fx; r.fy = fy; r.fz = fz; r.e = e; r.smin = smin;
  r.w[0] = w0; r.w[1] = w1; r.w[2] = w2; r.w[3] = w3; r.w[4] = w4; r.w[5] = w5;
  return r;
}

template <bool Energy, bool Periodic>
void lps_loop(const LpsData& L, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out) {
  RowArgs a = row_args(b, in, delta);
  a.theta = L.theta;
  a.m = L.m;
  a.a1 = 3.0 * L.K - 5.0 * L.G;
  a.G = L.G;
  a.inverse = L.inverse;
  const std::int64_t* off = b.offsets.data();
  const auto n = static_cast<std::int64_t>(in.n);
#pragma omp parallel for schedule(static) if (static_cast<std::size_t>(n) >= kOmpMinNodes)
  for (std::int64_t ii = 0; ii < n; ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    const double th = lps_theta_row<Periodic>(a, i, off[i], off[i + 1]);
    L.theta[i] = L.m[i] != 0.0 ? (3.0 / L.m[i]) * th : 0.0;
  }
  constexpr double inf = std::numeric_limits<double>::infinity();
  double v0 = 0, v1 = 0, v2 = 0, v3 = 0, v4 = 0, v5 = 0;
#pragma omp parallel for schedule(static) reduction(+ : v0, v1, v2, v3, v4, v5) if (static_cast<std::size_t>(n) >= kOmpMinNodes)
  for (std::int64_t ii = 0; ii < n; ++ii) {
    const auto i = static_cast<std::size_t>(ii);
    const std::int64_t k0 = off[i], k1 = off[i + 1];
    double* sb = stretch_scratch(static_cast<std::size_t>(k1 - k0));
    const RowSums r = lps_force_row<Energy, Periodic>(a, i, k0, k1, sb);
    v0 += r.w[0]; v1 += r.w[1]; v2 += r.w[2]; v3 += r.w[3]; v4 += r.w[4]; v5 += r.w[5];
    out.f[3 * i] += r.fx; out.f[3 * i + 1] += r.fy; out.f[3 * i + 2] += r.fz;
    out.s0_new[i] = r.smin < inf ? fail.s00 - fail.alpha * r.smin : DBL_MAX;
    if constexpr (Energy) out.energy[i] += r.e + 0.5 * L.K * L.theta[i] * L.theta[i];
    break_row(fail, in, b.broken.data(), a.partner, i, k0, k1, sb);
  }
  out.virial[0] += v0; out.virial[1] += v1; out.virial[2] += v2;
  out.virial[3] += v3; out.virial[4] += v4; out.virial[5] += v5;
}

void lps_entry(const LpsData& L, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out) {
  const bool e = out.energy != nullptr;
  if (in.per.any) {
    if (e) lps_loop<true, true>(L, delta, fail, b, in, out); else lps_loop<false, true>(L, delta, fail, b, in, out);
  } else {
    if (e) lps_loop<true, false>(L, delta, fail, b, in, out); else lps_loop<false, false>(L, delta, fail, b, in, out);
  }
}

void pmb_entry(double c, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out) {
  dispatch(PmbBond{c}, delta, f, b, in, out);
}
void pmb_per_bond_entry(const double* c, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out) {
  dispatch(PerBondPmb{c}, delta, f, b, in, out);
}
void table_entry(const TableData& t, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out) {
  dispatch(TableBond(t), delta, f, b, in, out);
}
