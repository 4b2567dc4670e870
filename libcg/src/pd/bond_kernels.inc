// Included by kernels_generic.cpp, kernels_avx2.cpp and kernels_avx512.cpp inside namespace
// cg::pd::kernels::CG_PD_ISA (distinct namespaces, so the instantiations never mix).
// Math: see cg/pd/model.hpp; storage and thread scheme: cg/pd/bonds.hpp and kernels.hpp.
// Each bond (i < j) is evaluated once; its force goes to both ends:
//   f_i += -ci V_j (x_i - x_j)/r,  f_j += +cj V_i (x_i - x_j)/r,
// with (ci, cj) from the bond functor (bond-based: c_dir f(s) beta; LPS: the state-based scalar).
constexpr double kNearZero = 2.2204e-16;  // LAMMPS PERI's NEAR_ZERO (dr below it is set to 0)
constexpr double kInf = std::numeric_limits<double>::infinity();


// ---- bond laws: libcg/src/pd/laws/ (force(BondState) and energy(BondState), inlined below) ----

// Scratch per thread for the per-bond values of one row (grows, never shrinks: no per-step allocation).
// 64-byte aligned: the row's scratch arrays start on 64-byte boundaries (strides rounded up to 8
// doubles), so (B) reads them with aligned vector loads.
inline double* row_scratch(std::size_t len) {
  thread_local std::vector<double> buf;
  if (buf.size() < len + 8) buf.resize(len + 256);
  const auto p = reinterpret_cast<std::uintptr_t>(buf.data());
  return reinterpret_cast<double*>((p + 63) & ~std::uintptr_t{63});
}

// How a periodic bond finds its current vector d = x_i - x_j: kNone (not periodic, or a row
// whose bonds all have image 0), kRound (minimum image per bond, d -= L round(d / L)), kShift
// (the bond's image from the reference, d -= n L: Bonds::image; the same bits as kRound while
// the images hold, with no division or rounding).
enum Img : int { kNone = 0, kRound = 1, kShift = 2 };

// d -= n L for the packed image code c (Bonds::image); n L is exact (n in {-1, 0, 1}).
__attribute__((always_inline)) inline void shift_by_image(std::uint8_t c, const Periodicity& per, double& dx, double& dy,
                                                          double& dz) {
  dx -= per.len[0] * static_cast<double>(image_n(c, 0));
  dy -= per.len[1] * static_cast<double>(image_n(c, 1));
  dz -= per.len[2] * static_cast<double>(image_n(c, 2));
}

struct RowArgs {
  const double* x;
  const double* vol;
  const std::int32_t* partner;
  double* r0v;  // sign bit = broken (null with coded lengths)
  // Coded lengths (Bonds::code, lengths), for the rows that take them; else null.
  std::uint8_t* code;
  const double* lengths;
  std::size_t nlengths;
  const std::uint8_t* no_fail;
  const double* s0;
  double s0_min;
  bool can_break;
  double delta, half_lc, pa, pb;
  Periodicity per;
  const std::uint8_t* image;        // per bond (Bonds::image), null: minimum image per bond
  const std::uint8_t* row_shifted;  // per row: has a bond with a nonzero image
  // Contact screen (cg/pd/contact.hpp): a bond may be in contact when r < min(c09 r0, cdmax)
  // (cg/core/peri.hpp: 0.9 r0 and 1.35 lc, with a relative margin of 1e-9; the hits are then evaluated exactly).
  // cdmax < 0 when contact is off.
  double c09, cdmax;
  const ContactParams* contact;
};

// takes_codes: the rows read coded lengths as they are; else coded bonds are decoded first
// (Bonds::decode_lengths, once: they keep r0 from then on).
inline RowArgs row_args(Bonds& bonds, const ForceInput& in, double delta, const Failure& fail, bool takes_codes) {
  if (!takes_codes) bonds.decode_lengths();
  const bool coded = bonds.coded();
  const peri::PartialVolumeCoefficients pv = peri::partial_volume_coefficients(delta, in.half_lc);
  RowArgs a{in.x, in.vol, bonds.partner.data(), coded ? nullptr : bonds.r0.data(),
            coded ? bonds.code.data() : nullptr, coded ? bonds.lengths.data() : nullptr, bonds.lengths.size(),
            in.no_fail, in.s0, in.s0_min,
            std::isfinite(fail.s00) && in.allow_break, delta, in.half_lc, pv.pa, pv.pb,
            in.per, bonds.image.empty() ? nullptr : bonds.image.data(),
            bonds.row_shifted.empty() ? nullptr : bonds.row_shifted.data(), peri::kContactFraction * (1.0 + 1e-9),
            in.contact ? peri::kContactReach * in.contact->lc * (1.0 + 1e-9) : -1.0, in.contact};
  return a;
}

// Where a thread puts what it adds to nodes of its window [lo, hi): F, 4 doubles per node
// (force density x, y, z and the stretch minimum: one 32-byte read-modify-write per bond end),
// and E (energy density, 1 per node).
struct Window {
  double* F;
  double* E;
  std::size_t lo;
};

#if defined(CG_PD_VEC256)
// p[0..2] -= v[0..2], p[3] = min(p[3], v[3]): one 32-byte read-modify-write.
__attribute__((always_inline)) inline void update4(double* __restrict p, __m256d v) {
  const __m256d w = _mm256_loadu_pd(p);
  _mm256_storeu_pd(p, _mm256_blend_pd(_mm256_sub_pd(w, v), _mm256_min_pd(v, w), 0x8));
}
#endif

// p[0..2] -= (gx, gy, gz), p[3] = min(p[3], s): one 32-byte read-modify-write.
inline void update4(double* __restrict p, double gx, double gy, double gz, double s) {
#if defined(CG_PD_VEC256)
  update4(p, _mm256_set_pd(s, gz, gy, gx));
#else
  p[0] -= gx; p[1] -= gy; p[2] -= gz;
  p[3] = std::min(p[3], s);
#endif
}

struct RowSums {
  double w[6] = {0, 0, 0, 0, 0, 0};
  std::size_t contacts = 0;
  std::size_t broken = 0;  // bonds this row broke
};

// The rest of a row after its bond terms (A): (B) the j-side scatter into the window (one
// 32-byte read-modify-write per bond, update4) and the row's stretch minimum; (C) failure
// bookkeeping on the stretches (LAMMPS: break when s > min(s0_i, s0_j) of the previous step);
// (D) when (A) saw a bond that may be in contact, the contact forces of the row's pairs
// (contact.cpp, exact, in bond order). Shared by every row kernel.
template <bool Energy>
__attribute__((always_inline)) inline RowSums row_tail(const RowArgs& a, std::size_t i, std::int64_t k0, std::size_t L,
                                                       const Window& win, const double* __restrict gx,
                                                       const double* __restrict gy, const double* __restrict gz,
                                                       const double* __restrict sv, const double* __restrict ev, double fx,
                                                       double fy, double fz, double e, double over, double hits) {
  const std::int32_t* __restrict partner = a.partner + k0;
  const double* r0v = a.r0v + k0;
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  // (B) (and the row's stretch minimum, for s0: the order of a min does not matter, there is no
  // -0 stretch and no NaN)
  double smin = kInf;
  {
    double* __restrict Fw = win.F;
    const std::size_t lo = win.lo;
    const std::size_t ii = i - lo;
    std::size_t q = 0;
#if defined(CG_PD_VEC256)
    __m256d mn = _mm256_set1_pd(kInf);
    for (; q + 4 <= L; q += 4) {
      // Four bonds' (gx, gy, gz, s) transposed into one vector each (the scratch is 64-byte
      // aligned and q a multiple of 4), then one 32-byte read-modify-write per bond end.
      const __m256d X = _mm256_load_pd(gx + q), Y = _mm256_load_pd(gy + q);
      const __m256d Z = _mm256_load_pd(gz + q), S = _mm256_load_pd(sv + q);
      mn = _mm256_min_pd(mn, S);
      const __m256d t0 = _mm256_unpacklo_pd(X, Y), t1 = _mm256_unpackhi_pd(X, Y);
      const __m256d t2 = _mm256_unpacklo_pd(Z, S), t3 = _mm256_unpackhi_pd(Z, S);
      const __m256d b[4] = {_mm256_permute2f128_pd(t0, t2, 0x20), _mm256_permute2f128_pd(t1, t3, 0x20),
                            _mm256_permute2f128_pd(t0, t2, 0x31), _mm256_permute2f128_pd(t1, t3, 0x31)};
      for (std::size_t k = 0; k < 4; ++k) {
        const std::size_t jj = static_cast<std::size_t>(partner[q + k]) - lo;
        update4(Fw + 4 * jj, b[k]);
        if constexpr (Energy) win.E[jj] += ev[q + k];
      }
    }
    alignas(32) double m4[4];
    _mm256_store_pd(m4, mn);
    smin = std::min(std::min(m4[0], m4[1]), std::min(m4[2], m4[3]));
#endif
    for (; q < L; ++q) {
      const std::size_t jj = static_cast<std::size_t>(partner[q]) - lo;
      update4(Fw + 4 * jj, gx[q], gy[q], gz[q], sv[q]);
      smin = std::min(smin, sv[q]);
      if constexpr (Energy) win.E[jj] += ev[q];
    }
    // Scalar on purpose: building a vector from the (A) sums stops GCC 12 from vectorizing (A).
    Fw[4 * ii] += fx;
    Fw[4 * ii + 1] += fy;
    Fw[4 * ii + 2] += fz;
    Fw[4 * ii + 3] = std::min(Fw[4 * ii + 3], smin);
    if constexpr (Energy) win.E[ii] += e;
  }
  RowSums rs;
  // (C)
  if (a.can_break && a.no_fail[i] == 0) {
    const double s0i = a.s0[i];
    if (over != 0.0) {
      double* br = a.r0v + k0;
      for (std::size_t q = 0; q < L; ++q) {
        const double sk = sv[q];
        if (sk == kInf) continue;
        const auto j = static_cast<std::size_t>(partner[q]);
        if (sk > std::min(s0i, a.s0[j]) && a.no_fail[j] == 0) {
          br[q] = -br[q];  // intact (> 0) -> broken
          ++rs.broken;
        }
      }
    }
  }
  // (D)
  if (hits != 0.0)
    rs.contacts = contact_bond_row(i, partner, r0v, L, *a.contact, x, vol, a.per, win.F, Energy ? win.E : nullptr, win.lo);
  return rs;
}


// One node's row of bonds: (A) the bond terms, vectorized (broken bonds masked), the i-side sums
// in registers and the j-side terms into scratch; (B) the j-side scatter into the window (one
// 32-byte read-modify-write per bond, update4); (C) failure bookkeeping on the stretches
// (LAMMPS: break when s > min(s0_i, s0_j) of the previous step); (D) when (A) saw a bond that
// may be in contact, the contact forces of the row's pairs (contact.cpp, exact, in bond order).
// noinline: OpenMP outlines the parallel region into a function without this file's
// target/optimize flags; this one keeps them.
template <class F, bool Energy, int Periodic, bool Uniform>
__attribute__((noinline)) RowSums pair_row(const F& fn, const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1,
                                           const Window& win, double* __restrict gx, double* __restrict gy,
                                           double* __restrict gz, double* __restrict sv, double* __restrict ev) {
  // gx .. ev: scratch of the row's length (64-byte aligned), restrict parameters (GCC honours restrict on
  // parameters, which lets the gathers from x vectorize next to these stores).
  const auto L = static_cast<std::size_t>(k1 - k0);
  gx = static_cast<double*>(__builtin_assume_aligned(gx, 64));
  gy = static_cast<double*>(__builtin_assume_aligned(gy, 64));
  gz = static_cast<double*>(__builtin_assume_aligned(gz, 64));
  sv = static_cast<double*>(__builtin_assume_aligned(sv, 64));
  ev = static_cast<double*>(__builtin_assume_aligned(ev, 64));
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner + k0;
  const double* r0v = a.r0v + k0;  // not restrict: (C) writes the broken flags (sign bits)
  const std::uint8_t* __restrict img = Periodic == kShift ? a.image + k0 : nullptr;
  const Periodicity per = a.per;
  const double delta = a.delta, half_lc = a.half_lc, pa = a.pa, pb = a.pb;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const double vi = vol[i];
  const F f = fn;
  double fx = 0, fy = 0, fz = 0, e = 0;
  double w0 = 0, w1 = 0, w2 = 0, w3 = 0, w4 = 0, w5 = 0;
  double hits = 0, over = 0;
  const double c09 = a.c09, cdmax = a.cdmax;
  // Breaking fast path: no bond of the row can break unless an intact one is stretched beyond
  // every threshold it could meet, min(s0_i, min_k s0_k).
  const double thr = a.can_break ? std::min(a.s0[i], a.s0_min) : kInf;
  // (A)
  for (std::size_t q = 0; q < L; ++q) {
    const std::int64_t j = partner[q];  // signed: GCC vectorizes the gathers with a signed index
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if constexpr (Periodic == kRound) a.per.apply(dx, dy, dz);
    if constexpr (Periodic == kShift) shift_by_image(img[q], per, dx, dy, dz);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double r0s = r0v[q];
    const double r0 = std::fabs(r0s);
    double dr = r - r0;
    dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
    const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
    hits += r < std::min(c09 * r0, cdmax) ? 1.0 : 0.0;
    // One division for 1/r0 and 1/r (LAMMPS divides twice; the results differ in the last bits).
    const double inv = 1.0 / (r * r0);
    const double ir0 = r * inv;
    const double s = dr * ir0;
    const BondState st{static_cast<std::size_t>(k0) + q, i, static_cast<std::size_t>(j), s, dr, r0, ir0, beta};
    const BondPair c = f.force(st);
    const double ci = c.i, cj = c.j;
    const double alive = r0s > 0.0 ? 1.0 : 0.0;
    const double g = -(alive * r0) * inv;  // -alive / r
    const double vj = Uniform ? vi : vol[j];  // uniform volumes: no gather
    const double ti = (ci * g) * vj, tj = (cj * g) * vi;
    fx += dx * ti;
    fy += dy * ti;
    fz += dz * ti;
    gx[q] = dx * tj;
    gy[q] = dy * tj;
    gz[q] = dz * tj;
    const double sq = alive != 0.0 ? s : kInf;
    sv[q] = sq;
    over += sq > thr && sq < kInf ? 1.0 : 0.0;
    if constexpr (Energy) {
      const BondPair en = f.energy(st);
      e += alive * (en.i * vj);
      ev[q] = alive * (en.j * vi);
      const double w = 0.5 * (vi * ti + vj * tj);
      w0 += w * dx * dx; w1 += w * dy * dy; w2 += w * dz * dz;
      w3 += w * dx * dy; w4 += w * dx * dz; w5 += w * dy * dz;
    }
  }
  RowSums rs = row_tail<Energy>(a, i, k0, L, win, gx, gy, gz, sv, ev, fx, fy, fz, e, over, hits);
  rs.w[0] = w0; rs.w[1] = w1; rs.w[2] = w2; rs.w[3] = w3; rs.w[4] = w4; rs.w[5] = w5;
  return rs;
}

inline int threads_for(std::size_t n) {
  if (n < kOmpMinNodes) return 1;
  return std::max(1, std::min(omp_get_max_threads(), static_cast<int>(n / 64)));
}

// Sums the thread windows into the node arrays in thread order and sets s0_new. E_out may be
// null (not wanted); on 1 thread the energy was written directly. With out.accel, also
// a = f * scale of each node (its final force) and this thread's minimum of s0_new (tmin[t]).
inline void reduce_windows(Scratch& sc, std::size_t n, const ForceOutput& out, const Failure& fail, bool energy,
                           std::size_t t) {
  const int T = sc.threads;
  double* __restrict f_out = out.f;
  double* __restrict acc = out.accel;
  const double* __restrict scale = out.accel_scale;
  double tmin = kInf;
#pragma omp for schedule(static)
  for (std::size_t j = 0; j < n; ++j) {
    double fx = 0, fy = 0, fz = 0, e = 0, sm = kInf;
    for (int u = 0; u < T; ++u) {
      const auto tt = static_cast<std::size_t>(u);
      if (j < sc.lo[tt] || j >= sc.hi[tt]) continue;
      const std::size_t jj = j - sc.lo[tt];
      const double* Ft = sc.F[tt].data() + 4 * jj;
      fx += Ft[0]; fy += Ft[1]; fz += Ft[2];
      sm = std::min(sm, Ft[3]);
      if (T > 1 && energy) e += sc.E[tt][jj];
    }
    f_out[3 * j] += fx; f_out[3 * j + 1] += fy; f_out[3 * j + 2] += fz;
    if (acc != nullptr) {
      const double s = scale[j];
      acc[3 * j] = f_out[3 * j] * s; acc[3 * j + 1] = f_out[3 * j + 1] * s; acc[3 * j + 2] = f_out[3 * j + 2] * s;
    }
    if (T > 1 && energy) out.energy[j] += e;
    // s0 for the next step: max over unbroken bonds of (s00 - alpha s) = s00 - alpha min(s).
    const double s0 = sm < kInf ? fail.s00 - fail.alpha * sm : DBL_MAX;
    out.s0_new[j] = s0;
    tmin = std::min(tmin, s0);
  }
  sc.tmin[t] = tmin;
}

// The generic bond loop (see the top of this file and kernels.hpp): threads own row blocks,
// row(a, i, k0, k1, window, 5 scratch arrays) evaluates one row, the windows are then reduced.
template <bool Energy, class Row>
void row_loop(const Row& row, double delta, const Failure& fail, Bonds& bonds, const ForceInput& in, ForceOutput& out,
              Scratch& sc) {
  const RowArgs a = row_args(bonds, in, delta, fail, requires { Row::kTakesCodes; });
  const std::int64_t* off = bonds.offsets.data();
  const std::size_t n = in.n;
  const int T = threads_for(n);
  sc.plan(bonds, n, T);
  if (Energy) sc.want_energy();
  double v0 = 0, v1 = 0, v2 = 0, v3 = 0, v4 = 0, v5 = 0;
  std::size_t nc = 0, nbroken = 0;
#pragma omp parallel num_threads(T) reduction(+ : v0, v1, v2, v3, v4, v5, nc, nbroken) if (T > 1)
  {
    const auto t = static_cast<std::size_t>(T > 1 ? omp_get_thread_num() : 0);
    const std::size_t lo = sc.lo[t], mid = sc.lo[t + 1], hi = sc.hi[t];
    Window w{sc.F[t].data(), nullptr, lo};
    if (Energy) w.E = T > 1 ? sc.E[t].data() : out.energy;
    for (std::size_t k = 0; k < hi - lo; ++k) {
      w.F[4 * k] = 0; w.F[4 * k + 1] = 0; w.F[4 * k + 2] = 0; w.F[4 * k + 3] = kInf;
    }
    if (T > 1 && Energy) std::fill(w.E, w.E + (hi - lo), 0.0);
    double* scr = row_scratch(5 * (sc.max_row + 8));  // once per thread (thread_local lookups are calls in PIC code)
    if constexpr (requires { row.rows(a, lo, mid, off, w, scr); }) {  // a kernel that loops over the rows itself
      const RowSums r = row.rows(a, lo, mid, off, w, scr);
      nc += r.contacts;
      nbroken += r.broken;
      if constexpr (Energy) {
        v0 += r.w[0]; v1 += r.w[1]; v2 += r.w[2]; v3 += r.w[3]; v4 += r.w[4]; v5 += r.w[5];
      }
    } else {
      for (std::size_t i = lo; i < mid; ++i) {
        if (off[i + 1] == off[i]) continue;
        const auto L = static_cast<std::size_t>(off[i + 1] - off[i]);
        double* sc0 = scr;
        // Scratch arrays of the row 64-byte aligned (their stride rounded up to 8 doubles).
        const std::size_t L8 = (L + 7) & ~std::size_t{7};
        const RowSums r = row(a, i, off[i], off[i + 1], w, sc0, sc0 + L8, sc0 + 2 * L8, sc0 + 3 * L8, sc0 + 4 * L8);
        nc += r.contacts;
        nbroken += r.broken;
        if constexpr (Energy) {
          v0 += r.w[0]; v1 += r.w[1]; v2 += r.w[2]; v3 += r.w[3]; v4 += r.w[4]; v5 += r.w[5];
        }
      }
    }
#pragma omp barrier
    reduce_windows(sc, n, out, fail, Energy, t);
  }
  out.virial[0] += v0; out.virial[1] += v1; out.virial[2] += v2;
  out.virial[3] += v3; out.virial[4] += v4; out.virial[5] += v5;
  out.contacts += nc;
  out.broken += nbroken;
  // The minimum is exact in any order: the same for every thread count.
  out.s0_new_min = *std::min_element(sc.tmin.begin(), sc.tmin.begin() + T);
  out.s0_new_min_done = true;
  out.accel_done = out.accel != nullptr;
}

#if defined(CG_PD_AVX512_ROWS)
// The hand-written rows are summed in the order they are written: no reassociation (the file's
// -fassociative-math is for the auto-vectorized loops), so reorganising them keeps their bits.
#pragma GCC push_options
#pragma GCC optimize("no-associative-math")
#include "pmb_row_avx512.inc"
#pragma GCC pop_options
#endif

// Periodic: the bonds' images when the bonds have them (rows without a shifted bond then run the
// non-periodic row), else the minimum image per bond.
template <class F, bool Energy, bool Periodic, bool Uniform>
void pair_loop(const F& fn, double delta, const Failure& fail, Bonds& bonds, const ForceInput& in, ForceOutput& out,
               Scratch& sc) {
  auto run = [&](auto mode) {
    constexpr int P = decltype(mode)::value;
    row_loop<Energy>(
        [&fn](const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1, const Window& w, double* gx, double* gy,
              double* gz, double* sv, double* ev) {
          if (P == kShift && a.row_shifted[i] == 0) return pair_row<F, Energy, kNone, Uniform>(fn, a, i, k0, k1, w, gx, gy, gz, sv, ev);
          return pair_row<F, Energy, P, Uniform>(fn, a, i, k0, k1, w, gx, gy, gz, sv, ev);
        },
        delta, fail, bonds, in, out, sc);
  };
#if defined(CG_PD_AVX512_ROWS)
  if constexpr (std::is_same_v<F, PmbBond>) {
    if (!Periodic || !bonds.image.empty()) {
      // Energy passes come here as non-uniform (dispatch); uniform volumes skip the volume gather.
      if (Energy && !Uniform && in.uniform_volume)
        row_loop<Energy>(PmbRows512<Periodic, true, Energy>{fn.c}, delta, fail, bonds, in, out, sc);
      else
        row_loop<Energy>(PmbRows512<Periodic, Uniform, Energy>{fn.c}, delta, fail, bonds, in, out, sc);
      return;
    }
  }
#endif
  if constexpr (!Periodic) run(std::integral_constant<int, kNone>{});
  else if (!bonds.image.empty()) run(std::integral_constant<int, kShift>{});
  else run(std::integral_constant<int, kRound>{});
}

// ---- linearized tensor bonds (TensorBond in kernels.hpp) ----
// Bond I -> J of class c (table t = td.table + kTensorStride c: xi, f0, C):
//   d = y_J - y_I (periodic image nearest to xi: d -= L round((d - xi)/L)), eta = d - xi,
//   g = f0 + C eta (force density per V_I V_J on I, along +eta for tension),
//   f_I += V_J g, f_J -= V_I g; w = f0.eta + 1/2 eta.C.eta, W_I += 1/2 V_J w, W_J += 1/2 V_I w;
//   virial sum F_I (x) (y_I - y_J) = -V_I V_J g (x) d (symmetric part). Stretch s = |d|/|xi| - 1
//   for failure and the contact screen as in pair_row.
template <bool Energy, bool Periodic, bool Uniform, bool WithF0>
__attribute__((noinline)) RowSums tensor_row(const TensorData& td, const RowArgs& a, std::size_t i, std::int64_t k0,
                                             std::int64_t k1, const Window& win, double* __restrict gx,
                                             double* __restrict gy, double* __restrict gz, double* __restrict sv,
                                             double* __restrict ev) {
  const auto L = static_cast<std::size_t>(k1 - k0);
  gx = static_cast<double*>(__builtin_assume_aligned(gx, 64));
  gy = static_cast<double*>(__builtin_assume_aligned(gy, 64));
  gz = static_cast<double*>(__builtin_assume_aligned(gz, 64));
  sv = static_cast<double*>(__builtin_assume_aligned(sv, 64));
  ev = static_cast<double*>(__builtin_assume_aligned(ev, 64));
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner + k0;
  const std::int32_t* __restrict cls = td.cls + k0;
  const double* col[kTensorStride];
  for (std::int64_t k = 0; k < kTensorStride; ++k) col[k] = td.table + k * td.classes;
  const double* r0v = a.r0v + k0;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const double vi = vol[i];
  // Periodic axes: image nearest to the reference vector (inverse length 0 on the others).
  const double Lx = a.per.len[0], Ly = a.per.len[1], Lz = a.per.len[2];
  const double iLx = a.per.p[0] ? 1.0 / Lx : 0.0, iLy = a.per.p[1] ? 1.0 / Ly : 0.0, iLz = a.per.p[2] ? 1.0 / Lz : 0.0;
  double fx = 0, fy = 0, fz = 0, e = 0;
  double w0 = 0, w1 = 0, w2 = 0, w3 = 0, w4 = 0, w5 = 0;
  double hits = 0, over = 0;
  const double c09 = a.c09, cdmax = a.cdmax;
  const double thr = a.can_break ? std::min(a.s0[i], a.s0_min) : kInf;
  for (std::size_t q = 0; q < L; ++q) {
    const std::int64_t j = partner[q];
    const TensorBond t = load_tensor<WithF0>(col, cls[q]);
    const double zx = t.zx, zy = t.zy, zz = t.zz;
    double dx = x[3 * j] - xi, dy = x[3 * j + 1] - yi, dz = x[3 * j + 2] - zi;
    if constexpr (Periodic) {
      dx -= Lx * std::nearbyint((dx - zx) * iLx);
      dy -= Ly * std::nearbyint((dy - zy) * iLy);
      dz -= Lz * std::nearbyint((dz - zz) * iLz);
    }
    const double ex = dx - zx, ey = dy - zy, ez = dz - zz;
    // Without f0 here the model adds the nodes' constant sums of V_J f0 (laws/tensor.hpp).
    const TensorForce g = tensor_force<WithF0>(t, ex, ey, ez);
    const double gfx = g.x, gfy = g.y, gfz = g.z;
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double r0s = r0v[q];
    const double r0 = std::fabs(r0s);
    const double s = (r - r0) / r0;
    hits += r < std::min(c09 * r0, cdmax) ? 1.0 : 0.0;
    const double alive = r0s > 0.0 ? 1.0 : 0.0;
    const double vj = Uniform ? vi : vol[j];
    const double ai = alive * vj, aj = alive * vi;
    fx += ai * gfx;
    fy += ai * gfy;
    fz += ai * gfz;
    gx[q] = aj * gfx;
    gy[q] = aj * gfy;
    gz[q] = aj * gfz;
    const double sq = alive != 0.0 ? s : kInf;
    sv[q] = sq;
    over += sq > thr && sq < kInf ? 1.0 : 0.0;
    if constexpr (Energy) {
      const double wb = tensor_energy(t, g, ex, ey, ez);
      e += 0.5 * ai * wb;
      ev[q] = 0.5 * aj * wb;
      const double vv = -ai * vi;
      w0 += vv * gfx * dx; w1 += vv * gfy * dy; w2 += vv * gfz * dz;
      w3 += vv * 0.5 * (gfx * dy + gfy * dx); w4 += vv * 0.5 * (gfx * dz + gfz * dx); w5 += vv * 0.5 * (gfy * dz + gfz * dy);
    }
  }
  RowSums rs = row_tail<Energy>(a, i, k0, L, win, gx, gy, gz, sv, ev, fx, fy, fz, e, over, hits);
  rs.w[0] = w0; rs.w[1] = w1; rs.w[2] = w2; rs.w[3] = w3; rs.w[4] = w4; rs.w[5] = w5;
  return rs;
}

void tensor_entry(const TensorData& td, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  const bool e = out.energy != nullptr, u = in.uniform_volume, p = in.per.any;
  auto run = [&](auto energy, auto periodic, auto uniform) {
    constexpr bool E = decltype(energy)::value, P = decltype(periodic)::value, U = decltype(uniform)::value;
    row_loop<E>(
        [&td](const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1, const Window& w, double* gx, double* gy,
              double* gz, double* sv, double* ev) {
          if (td.f0_in_nodes) return tensor_row<E, P, U, false>(td, a, i, k0, k1, w, gx, gy, gz, sv, ev);
          return tensor_row<E, P, U, true>(td, a, i, k0, k1, w, gx, gy, gz, sv, ev);
        },
        td.horizon, f, b, in, out, sc);
  };
  using T = std::true_type;
  using F = std::false_type;
  if (p) {
    if (e) run(T{}, T{}, F{}); else if (u) run(F{}, T{}, T{}); else run(F{}, T{}, F{});
  } else {
    if (e) run(T{}, F{}, F{}); else if (u) run(F{}, F{}, T{}); else run(F{}, F{}, F{});
  }
}

template <class F>
void dispatch(const F& fn, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  const bool e = out.energy != nullptr, u = in.uniform_volume;
  if (in.per.any) {
    if (e) pair_loop<F, true, true, false>(fn, delta, fail, b, in, out, sc);
    else if (u) pair_loop<F, false, true, true>(fn, delta, fail, b, in, out, sc);
    else pair_loop<F, false, true, false>(fn, delta, fail, b, in, out, sc);
  } else {
    if (e) pair_loop<F, true, false, false>(fn, delta, fail, b, in, out, sc);
    else if (u) pair_loop<F, false, false, true>(fn, delta, fail, b, in, out, sc);
    else pair_loop<F, false, false, false>(fn, delta, fail, b, in, out, sc);
  }
}

// LPS dilatation sums of one row: theta_i += w r0 e V_j beta, theta_j += w r0 e V_i beta.
template <int Periodic, bool Inverse>
__attribute__((noinline)) void lps_theta_row(const RowArgs& a, std::size_t i, std::int64_t k0, std::int64_t k1,
                                             double* __restrict TH, std::size_t lo, double* __restrict tv) {
  const auto L = static_cast<std::size_t>(k1 - k0);
  const double* __restrict x = a.x;
  const double* __restrict vol = a.vol;
  const std::int32_t* __restrict partner = a.partner + k0;
  const double* __restrict r0v = a.r0v + k0;  // sign bit = broken
  const std::uint8_t* __restrict img = Periodic == kShift ? a.image + k0 : nullptr;
  const Periodicity per = a.per;
  const double delta = a.delta, half_lc = a.half_lc, pa = a.pa, pb = a.pb;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2], vi = vol[i];
  double th = 0;
  for (std::size_t q = 0; q < L; ++q) {
    const std::int64_t j = partner[q];  // signed: GCC vectorizes the gathers with a signed index
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    if constexpr (Periodic == kRound) a.per.apply(dx, dy, dz);
    if constexpr (Periodic == kShift) shift_by_image(img[q], per, dx, dy, dz);
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double r0s = r0v[q];
    const double r0 = std::fabs(r0s);
    double dr = r - r0;
    dr = std::fabs(dr) < kNearZero ? 0.0 : dr;
    const double beta = std::fabs(r0 - delta) <= half_lc ? pa * r0 + pb : 1.0;
    // LAMMPS: w r0 e with w = 1/r0 (inverse influence) or 1; w r0 = 1 up to round-off.
    const double t = (Inverse ? 1.0 : r0) * dr * beta * (r0s > 0.0 ? 1.0 : 0.0);
    th += t * vol[j];
    tv[q] = t * vi;
  }
  TH[i - lo] += th;
  for (std::size_t q = 0; q < L; ++q) TH[static_cast<std::size_t>(partner[q]) - lo] += tv[q];
}

template <bool Energy, bool Periodic, bool Inverse>
void lps_loop(const LpsData& Ld, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  const RowArgs a = row_args(b, in, delta, fail, false);
  const std::int64_t* off = b.offsets.data();
  const std::size_t n = in.n;
  const int T = threads_for(n);
  sc.plan(b, n, T);
  sc.node_a.resize(n);
  sc.node_b.resize(n);
  double* theta = Ld.theta;
  const double* m = Ld.m;
  double* tm = sc.node_a.data();
  double* im = sc.node_b.data();
#pragma omp parallel num_threads(T) if (T > 1)
  {
    const auto t = static_cast<std::size_t>(T > 1 ? omp_get_thread_num() : 0);
    const std::size_t lo = sc.lo[t], mid = sc.lo[t + 1], hi = sc.hi[t];
    double* TH = T > 1 ? sc.S[t].data() : theta;
    if (T > 1) std::fill(TH, TH + (hi - lo), 0.0);
    else std::fill(theta, theta + n, 0.0);
    double* scr = row_scratch(sc.max_row);
    const bool shift = Periodic && a.image != nullptr;
    for (std::size_t i = lo; i < mid; ++i) {
      if (off[i + 1] == off[i]) continue;
      if (!Periodic || (shift && a.row_shifted[i] == 0)) lps_theta_row<kNone, Inverse>(a, i, off[i], off[i + 1], TH, lo, scr);
      else if (shift) lps_theta_row<kShift, Inverse>(a, i, off[i], off[i + 1], TH, lo, scr);
      else lps_theta_row<kRound, Inverse>(a, i, off[i], off[i + 1], TH, lo, scr);
    }
#pragma omp barrier
#pragma omp for schedule(static)
    for (std::size_t j = 0; j < n; ++j) {
      double th = 0;
      if (T > 1) {
        for (int c = 0; c < T; ++c) {
          const auto cc = static_cast<std::size_t>(c);
          if (j >= sc.lo[cc] && j < sc.hi[cc]) th += sc.S[cc][j - sc.lo[cc]];
        }
      } else {
        th = theta[j];
      }
      theta[j] = m[j] != 0.0 ? (3.0 / m[j]) * th : 0.0;
      im[j] = m[j] != 0.0 ? 1.0 / m[j] : 0.0;
      tm[j] = theta[j] * im[j];
    }
  }
  const LpsBond<Inverse> fn{3.0 * Ld.K - 5.0 * Ld.G, 15.0 * Ld.G, tm, im, theta};
  if (!Energy && in.uniform_volume) pair_loop<LpsBond<Inverse>, Energy, Periodic, true>(fn, delta, fail, b, in, out, sc);
  else pair_loop<LpsBond<Inverse>, Energy, Periodic, false>(fn, delta, fail, b, in, out, sc);
  if constexpr (Energy)
    for (std::size_t i = 0; i < n; ++i) out.energy[i] += 0.5 * Ld.K * theta[i] * theta[i];
}

void lps_entry(const LpsData& L, double delta, const Failure& fail, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  const bool e = out.energy != nullptr;
  if (L.inverse) {
    if (in.per.any) {
      if (e) lps_loop<true, true, true>(L, delta, fail, b, in, out, sc); else lps_loop<false, true, true>(L, delta, fail, b, in, out, sc);
    } else {
      if (e) lps_loop<true, false, true>(L, delta, fail, b, in, out, sc); else lps_loop<false, false, true>(L, delta, fail, b, in, out, sc);
    }
  } else {
    if (in.per.any) {
      if (e) lps_loop<true, true, false>(L, delta, fail, b, in, out, sc); else lps_loop<false, true, false>(L, delta, fail, b, in, out, sc);
    } else {
      if (e) lps_loop<true, false, false>(L, delta, fail, b, in, out, sc); else lps_loop<false, false, false>(L, delta, fail, b, in, out, sc);
    }
  }
}

void pmb_entry(double c, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  dispatch(PmbBond{c}, delta, f, b, in, out, sc);
}
void pmb_per_bond_entry(const double* c, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  dispatch(PerBondPmb{c}, delta, f, b, in, out, sc);
}
void table_entry(const TableData& t, double delta, const Failure& f, Bonds& b, const ForceInput& in, ForceOutput& out, Scratch& sc) {
  dispatch(TableBond(t), delta, f, b, in, out, sc);
}

// ---- contact (cg/pd/contact.hpp) ----
// A branch-free (vectorized) pass flags a node's candidates that may be in contact, with a
// relative margin of 1e-9 (the vector body and the remainder loop may round differently); rows
// with a flag then evaluate those exactly and sum them in candidate (= node index) order in
// contact.cpp, so the force does not depend on which out-of-contact candidates the current list
// holds nor on their position in it (bitwise restarts).
template <bool Periodic>
__attribute__((noinline)) std::size_t contact_row(std::size_t i, const std::int32_t* __restrict pa, std::int64_t k0,
                                                  std::int64_t k1, const ContactParams& p, const double* __restrict x,
                                                  const double* __restrict x0, const double* __restrict vol,
                                                  const Periodicity& per, double* __restrict f, double* __restrict energy,
                                                  double* __restrict flag) {
  const double dmax = peri::kContactReach * p.lc;
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2];
  const double ai = x0[3 * i], bi = x0[3 * i + 1], ci = x0[3 * i + 2];
  const auto L = static_cast<std::size_t>(k1 - k0);
  const std::int32_t* __restrict row = pa + k0;
  double any = 0;
  for (std::size_t q = 0; q < L; ++q) {
    const std::int64_t j = row[q];
    double dx = xi - x[3 * j], dy = yi - x[3 * j + 1], dz = zi - x[3 * j + 2];
    double ax = ai - x0[3 * j], ay = bi - x0[3 * j + 1], az = ci - x0[3 * j + 2];
    if constexpr (Periodic) {
      per.apply(dx, dy, dz);
      per.apply(ax, ay, az);
    }
    const double rsq = dx * dx + dy * dy + dz * dz;
    const double d = std::min(peri::kContactFraction * std::sqrt(ax * ax + ay * ay + az * az), dmax) * (1.0 + 1e-9);
    const double on = rsq < d * d ? 1.0 : 0.0;
    flag[q] = on;
    any += on;
  }
  if (any == 0.0) return 0;
  return contact_row_sum(i, row, L, flag, p, x, x0, vol, per, f, energy);
}

template <bool Periodic, bool Energy>
std::size_t contact_loop(const std::int64_t* off, const std::int32_t* pa, const ContactParams& p, const double* x,
                         const double* x0, const double* vol, std::size_t n, const Periodicity& per, double* f,
                         double* energy) {
  const auto nn = static_cast<std::int64_t>(n);
  std::size_t max_row = 0;
  for (std::size_t i = 0; i < n; ++i) max_row = std::max(max_row, static_cast<std::size_t>(off[i + 1] - off[i]));
  std::size_t hits = 0;
#pragma omp parallel reduction(+ : hits) if (n >= kOmpMinNodes)
  {
    double* scr = row_scratch(max_row);  // once per thread
#pragma omp for schedule(static)
    for (std::int64_t ii = 0; ii < nn; ++ii) {
      const auto i = static_cast<std::size_t>(ii);
      if (off[i + 1] == off[i]) continue;
      hits += contact_row<Periodic>(i, pa, off[i], off[i + 1], p, x, x0, vol, per, f, Energy ? energy : nullptr, scr);
    }
  }
  return hits / 2;  // each pair is in both rows
}

std::size_t contact_entry(const std::int64_t* off, const std::int32_t* pa, const ContactParams& p, const double* x, const double* x0,
                          const double* vol, std::size_t n, const Periodicity& per, double* f, double* energy) {
  if (off[n] == 0) return 0;
  if (per.any) {
    if (energy) return contact_loop<true, true>(off, pa, p, x, x0, vol, n, per, f, energy);
    return contact_loop<true, false>(off, pa, p, x, x0, vol, n, per, f, energy);
  }
  if (energy) return contact_loop<false, true>(off, pa, p, x, x0, vol, n, per, f, energy);
  return contact_loop<false, false>(off, pa, p, x, x0, vol, n, per, f, energy);
}
