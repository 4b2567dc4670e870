// Included by bond_kernels.inc in the AVX-512 build only (kernels_avx512.cpp defines
// CG_PD_AVX512_ROWS): the PMB bond rows (forces, and energies with the virial for thermo rows)
// written with 512-bit intrinsics.
//
// The same bond terms as pair_row<PmbBond, ...> (the math at the top of bond_kernels.inc and
// laws/pmb.hpp, element by element the same operations), organised differently:
//  - every bond is in an 8-lane vector, the row's last partial vector under a lane mask (GCC's
//    auto-vectorized pair_row runs that remainder through a 256-bit and a scalar loop: on the
//    ~48-bond rows of the projectile benchmark a fifth of the row time);
//  - the j-side force and stretch of each 8 bonds are transposed in registers and added into the
//    thread's window right away (pair_row stores them to scratch and reads them back in (B));
//  - the failure pass (C) tests a whole vector of stretches against the row's threshold and
//    visits only the bonds above it;
//  - a thread's rows run in one call (row_loop's block form), the vector constants set once;
//  - a row's vectors are software-pipelined in three stages (pmb_row512);
//  - coded lengths (Bonds::code, at most 16 distinct) are looked up in registers, with the
//    partial-volume factor of each length (computed once by the same vector operations).
// Partners within one row are distinct, so the 8 window updates of a vector never overlap.
// The i-side sums are added lane-wise and reduced at the end of the row: another summation order
// than pair_row's (the kernel test compares the instruction sets to 1e-12 relative). This file is
// compiled without reassociation (bond_kernels.inc), so every sum runs in the order written here.

// std::min(a, b) (b < a ? b : a), defined here: GCC does not inline std::min, compiled with the
// file's reassociation, into this file's functions compiled without it.
__attribute__((always_inline)) inline double min_of(double a, double b) { return b < a ? b : a; }

// The positions of the 8 partners j[0..8) as three vectors (x, y, z), from one masked 256-bit
// load per partner (x[3j], x[3j+1], x[3j+2]; the fourth element is not read) and a transpose.
__attribute__((always_inline)) inline void gather_xyz8(const double* __restrict x, const std::int32_t* j, __mmask8 m,
                                                       __m512d& X, __m512d& Y, __m512d& Z) {
  __m256d p[8];
  if (m == 0xff) {
    for (int k = 0; k < 8; ++k) p[k] = _mm256_maskz_loadu_pd(0x7, x + 3 * static_cast<std::int64_t>(j[k]));
  } else {
    for (int k = 0; k < 8; ++k)
      p[k] = (m >> k) & 1 ? _mm256_maskz_loadu_pd(0x7, x + 3 * static_cast<std::int64_t>(j[k])) : _mm256_setzero_pd();
  }
  // a_k = (p_k, p_{k+4}): x_k y_k z_k . x_{k+4} y_{k+4} z_{k+4} .
  const __m512d a0 = _mm512_insertf64x4(_mm512_castpd256_pd512(p[0]), p[4], 1);
  const __m512d a1 = _mm512_insertf64x4(_mm512_castpd256_pd512(p[1]), p[5], 1);
  const __m512d a2 = _mm512_insertf64x4(_mm512_castpd256_pd512(p[2]), p[6], 1);
  const __m512d a3 = _mm512_insertf64x4(_mm512_castpd256_pd512(p[3]), p[7], 1);
  // (x0 x1 z0 z1 | x4 x5 z4 z5), (y0 y1 . . | y4 y5 . .), and the same for bonds 2, 3, 6, 7.
  const __m512d l01 = _mm512_unpacklo_pd(a0, a1), h01 = _mm512_unpackhi_pd(a0, a1);
  const __m512d l23 = _mm512_unpacklo_pd(a2, a3), h23 = _mm512_unpackhi_pd(a2, a3);
  // The bonds in lane order: x0 .. x7 from (x0 x1 . . | x4 x5 . .) and (x2 x3 . . | x6 x7 . .), z and y alike.
  const __m512i ix = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), iz = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  X = _mm512_permutex2var_pd(l01, ix, l23);
  Y = _mm512_permutex2var_pd(h01, ix, h23);
  Z = _mm512_permutex2var_pd(l01, iz, l23);
}

// Window updates of 8 bonds: F[4 j_k + 0..2] -= (gx, gy, gz)_k, F[4 j_k + 3] = min(., s_k) for the
// lanes of m (update4's operations: a 32-byte read-modify-write per bond end; a whole vector's
// in pairs of bond ends k, k + 4, one 512-bit subtraction and masked minimum per pair).
__attribute__((always_inline)) inline void scatter8(double* __restrict Fw, const std::int32_t* j, std::size_t lo,
                                                    __mmask8 m, __m512d gx, __m512d gy, __m512d gz, __m512d s) {
  // (gx0 gy0 gx2 gy2 | gx4 gy4 gx6 gy6), (gx1 gy1 ...), (gz0 s0 gz2 s2 | ...), (gz1 s1 ...).
  const __m512d t0 = _mm512_unpacklo_pd(gx, gy), t1 = _mm512_unpackhi_pd(gx, gy);
  const __m512d t2 = _mm512_unpacklo_pd(gz, s), t3 = _mm512_unpackhi_pd(gz, s);
  const __m512i lo2 = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi2 = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  // b[k] = (bond k | bond k + 4) for k = 0 (t0, t2 low pairs), 2 (high pairs), and 1, 3 from t1, t3.
  __m512d b[4] = {_mm512_permutex2var_pd(t0, lo2, t2), _mm512_permutex2var_pd(t1, lo2, t3),
                  _mm512_permutex2var_pd(t0, hi2, t2), _mm512_permutex2var_pd(t1, hi2, t3)};
  // The window's address of node 0 (it may lie before the window; only nodes >= lo are reached),
  // so an entry's address is one shift and one add from its node index.
  const std::uintptr_t base = reinterpret_cast<std::uintptr_t>(Fw) - 32 * lo;
  auto entry = [&](int k) {
    return reinterpret_cast<double*>(base + 32 * static_cast<std::uintptr_t>(static_cast<std::uint32_t>(j[k])));
  };
  auto update = [&](int k) {  // update4 with the minimum merged into the difference under a lane mask
    double* p = entry(k);
    const __m256d v = k < 4 ? _mm512_castpd512_pd256(b[k]) : _mm512_extractf64x4_pd(b[k - 4], 1);
    const __m256d w = _mm256_loadu_pd(p);
    _mm256_storeu_pd(p, _mm256_mask_min_pd(_mm256_sub_pd(w, v), 0x8, v, w));
  };
  if (m == 0xff) {  // a whole vector: the bond ends k and k + 4 in one 512-bit update, no test per lane
    for (int k = 0; k < 4; ++k) {
      double *p = entry(k), *q = entry(k + 4);
      const __m512d w = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(p)), _mm256_loadu_pd(q), 1);
      const __m512d r = _mm512_mask_min_pd(_mm512_sub_pd(w, b[k]), 0x88, b[k], w);
      _mm256_storeu_pd(p, _mm512_castpd512_pd256(r));
      _mm256_storeu_pd(q, _mm512_extractf64x4_pd(r, 1));
    }
  } else {
    for (int k = 0; k < 8; ++k)
      if (((m >> k) & 1) != 0) update(k);
  }
}

// E[j_k - lo] += e_k for the lanes of m (energy density shares of the j ends).
__attribute__((always_inline)) inline void scatter_energy8(double* __restrict E, const std::int32_t* j, std::size_t lo,
                                                           __mmask8 m, __m512d e) {
  alignas(64) double ev[8];
  _mm512_store_pd(ev, e);
  for (int k = 0; k < 8; ++k)
    if (((m >> k) & 1) != 0) E[static_cast<std::size_t>(j[k]) - lo] += ev[k];
}

// Failure bookkeeping (C) of a row from its stretches sv (kInf for broken bonds): a bond breaks
// when s > min(s0_i, s0_j) of the previous step and neither end is exempt. thr = min(s0_i, min_k
// s0_k) <= min(s0_i, s0_j), so only the lanes above thr are looked at.
inline std::size_t fail_row(const RowArgs& a, std::size_t i, std::int64_t k0, std::size_t L, const double* sv,
                            double thr) {
  std::size_t broken = 0;
  const std::int32_t* partner = a.partner + k0;
  const double s0i = a.s0[i];
  for (std::size_t q = 0; q < L; q += 8) {
    const __mmask8 m = static_cast<__mmask8>(L - q >= 8 ? 0xff : (1u << (L - q)) - 1);
    const __m512d s = _mm512_maskz_load_pd(m, sv + q);
    auto over = static_cast<unsigned>(_mm512_mask_cmp_pd_mask(m, s, _mm512_set1_pd(thr), _CMP_GT_OQ) &
                                      _mm512_mask_cmp_pd_mask(m, s, _mm512_set1_pd(kInf), _CMP_LT_OQ));
    while (over != 0) {
      const auto k = static_cast<std::size_t>(__builtin_ctz(over));
      over &= over - 1;
      const auto j = static_cast<std::size_t>(partner[q + k]);
      if (sv[q + k] > min_of(s0i, a.s0[j]) && a.no_fail[j] == 0) {
        const auto b = static_cast<std::size_t>(k0) + q + k;
        if (a.code != nullptr)
          a.code[b] |= Bonds::kBrokenCode;
        else
          a.r0v[b] = -a.r0v[b];  // intact (> 0) -> broken
        ++broken;
      }
    }
  }
  return broken;
}

// The end of a PMB row: the i-side sums into the window, then (C) and (D) as in row_tail.
// E: with energies (the i-side energy e into the window's E; contact energies too).
template <bool E>
inline RowSums pmb_row512_tail(const RowArgs& a, std::size_t i, std::int64_t k0, std::size_t L, const Window& win,
                               double* sv, __m512d fx, __m512d fy, __m512d fz, __m512d mn, __m512d e, double thr,
                               bool hits, bool over) {
  double* Fi = win.F + 4 * (i - win.lo);
  Fi[0] += _mm512_reduce_add_pd(fx);
  Fi[1] += _mm512_reduce_add_pd(fy);
  Fi[2] += _mm512_reduce_add_pd(fz);
  Fi[3] = min_of(Fi[3], _mm512_reduce_min_pd(mn));
  if constexpr (E) win.E[i - win.lo] += _mm512_reduce_add_pd(e);
  RowSums rs;
  if (over && a.can_break && a.no_fail[i] == 0) rs.broken = fail_row(a, i, k0, L, sv, thr);
  if (hits) {
    const double* r0v = a.r0v != nullptr ? a.r0v + k0 : sv + ((L + 7) & ~std::size_t{7});
    if (a.code != nullptr) {  // the row's signed lengths, past its stretches in the row scratch
      double* r = sv + ((L + 7) & ~std::size_t{7});
      for (std::size_t q = 0; q < L; ++q)
        r[q] = Bonds::signed_length(a.code[static_cast<std::size_t>(k0) + q], a.lengths);
    }
    rs.contacts =
        contact_bond_row(i, a.partner + k0, r0v, L, *a.contact, a.x, a.vol, a.per, win.F, E ? win.E : nullptr, win.lo);
  }
  return rs;
}

// Stage 1's results for 8 bonds: the bond vectors d, lengths r, reference lengths, the
// partial-volume factors, and the lanes of the row (m) and of its intact bonds (alive)
// (PmbRow8::lengths).
struct Pre8 {
  __m512d dx, dy, dz, r, r0, beta;
  __mmask8 m, alive;
};

// The j-side terms of 8 bonds for the window (force density per bond end and stretch; kInf for
// broken bonds and lanes outside the row).
struct Ends8 {
  __m512d gx, gy, gz, s;
  __mmask8 m;
  __m512d e;  // energy density share of the j ends (with energies)
};

// The constants of the PMB bond terms as vectors, set once per thread's block of rows.
struct PmbConst8 {
  __m512d cc, one, delta, half_lc, pa, pb, near0, c09, cdmax, inf;
  // Per axis, n L for the image codes' 2 bits c (n = c - 1) at table entries c and c + 4 (a
  // lookup by the code's low 3 bits): L times -1, 0, 1 and 2 (unused), the products the image
  // codes mean (exact).
  __m512d shift[3];
  // Coded lengths: the lengths and their partial-volume factors, entries 0-7 and 8-15.
  __m512d len[2], beta[2];
  PmbConst8(double c, const RowArgs& a)
      : cc(_mm512_set1_pd(c)),
        one(_mm512_set1_pd(1.0)),
        delta(_mm512_set1_pd(a.delta)),
        half_lc(_mm512_set1_pd(a.half_lc)),
        pa(_mm512_set1_pd(a.pa)),
        pb(_mm512_set1_pd(a.pb)),
        near0(_mm512_set1_pd(kNearZero)),
        c09(_mm512_set1_pd(a.c09)),
        cdmax(_mm512_set1_pd(a.cdmax)),
        inf(_mm512_set1_pd(kInf)),
        shift{image_shifts(a.per.len[0]), image_shifts(a.per.len[1]), image_shifts(a.per.len[2])} {
    if (a.code == nullptr) return;
    double t[16] = {};
    for (std::size_t q = 0; q < 16; ++q) t[q] = a.lengths[q < a.nlengths ? q : 0];  // spare entries: never indexed
    for (int h = 0; h < 2; ++h) {
      len[h] = _mm512_loadu_pd(t + 8 * h);
      beta[h] = partial_volume(len[h]);
    }
  }
  // The partial-volume factor of reference lengths r0 (LAMMPS'; the formula of bonds.hpp).
  __m512d partial_volume(__m512d r0) const {
    const __mmask8 partial = _mm512_cmp_pd_mask(_mm512_abs_pd(_mm512_sub_pd(r0, delta)), half_lc, _CMP_LE_OQ);
    return _mm512_mask_blend_pd(partial, one, _mm512_fmadd_pd(pa, r0, pb));
  }
  static __m512d image_shifts(double L) {
    const double t[4] = {L * -1.0, L * 0.0, L * 1.0, L * 2.0};
    return _mm512_setr_pd(t[0], t[1], t[2], t[3], t[0], t[1], t[2], t[3]);
  }
};

// The bond terms of one row, 8 bonds at a time (see the top of this file); the i-side sums and
// the row's flags are accumulated in the members. Coded: the lengths are Bonds::code's.
template <int Periodic, bool Uniform, bool Energy, bool Coded>
struct PmbRow8 {
  const RowArgs& a;
  const PmbConst8& k;
  std::int64_t k0;
  std::size_t L;
  const std::int32_t* partner;
  const double* r0v;         // or null with codes:
  const std::uint8_t* code;  // coded lengths (Bonds::code)
  __m512d xi, yi, zi, vvi, vthr;
  __m512d fx = _mm512_setzero_pd(), fy = _mm512_setzero_pd(), fz = _mm512_setzero_pd(), mn;
  unsigned hits = 0, over = 0;
  __m512d e = _mm512_setzero_pd();                                                // i-side energy (Energy)
  __m512d w[6] = {_mm512_setzero_pd(), _mm512_setzero_pd(), _mm512_setzero_pd(),  // virial xx yy zz xy xz yz
                  _mm512_setzero_pd(), _mm512_setzero_pd(), _mm512_setzero_pd()};

  PmbRow8(const PmbConst8& kc, const RowArgs& args, std::size_t i, std::int64_t first, std::size_t len, double thr)
      : a(args),
        k(kc),
        k0(first),
        L(len),
        partner(args.partner + first),
        r0v(args.r0v != nullptr ? args.r0v + first : nullptr),
        code(args.code != nullptr ? args.code + first : nullptr),
        xi(_mm512_set1_pd(args.x[3 * i])),
        yi(_mm512_set1_pd(args.x[3 * i + 1])),
        zi(_mm512_set1_pd(args.x[3 * i + 2])),
        vvi(_mm512_set1_pd(args.vol[i])),
        vthr(_mm512_set1_pd(thr)),
        mn(kc.inf) {}

  // d = x_i - x_j of bonds q .. q+7 (the bond's image subtracted on periodic rows).
  __attribute__((always_inline)) void vectors(std::size_t q, __mmask8 m, __m512d& dx, __m512d& dy, __m512d& dz) const {
    __m512d X, Y, Z;
    gather_xyz8(a.x, partner + q, m, X, Y, Z);
    dx = _mm512_sub_pd(xi, X);
    dy = _mm512_sub_pd(yi, Y);
    dz = _mm512_sub_pd(zi, Z);
    if constexpr (Periodic == kShift) {
      // n L per axis from the packed image code (2 bits per axis c, n = c - 1) by table lookup.
      const __m512i code = _mm512_cvtepu8_epi64(_mm_maskz_loadu_epi8(m, a.image + k0 + q));
      dx = _mm512_sub_pd(dx, _mm512_permutexvar_pd(code, k.shift[0]));
      dy = _mm512_sub_pd(dy, _mm512_permutexvar_pd(_mm512_srli_epi64(code, 2), k.shift[1]));
      dz = _mm512_sub_pd(dz, _mm512_permutexvar_pd(_mm512_srli_epi64(code, 4), k.shift[2]));
    }
  }

  // The bond terms of bonds q .. q+7 (the lanes of the row in m) in two stages, so that the
  // square root of one vector and the division of the one before it run side by side.
  // Stage 1: the bond vectors, lengths (square root), reference lengths and volume factors.
  __attribute__((always_inline)) Pre8 lengths(std::size_t q) {
    Pre8 p;
    p.m = static_cast<__mmask8>(L - q >= 8 ? 0xff : (1u << (L - q)) - 1);
    if constexpr (Coded) {  // low 4 bits: the length's entry; bit 7: broken
      const __m512i c = _mm512_cvtepu8_epi64(_mm_maskz_loadu_epi8(p.m, code + q));
      p.r0 = _mm512_permutex2var_pd(k.len[0], c, k.len[1]);
      p.beta = _mm512_permutex2var_pd(k.beta[0], c, k.beta[1]);
      p.alive = _mm512_mask_testn_epi64_mask(p.m, c, _mm512_set1_epi64(Bonds::kBrokenCode));
    } else {
      const __m512d r0s = _mm512_maskz_loadu_pd(p.m, r0v + q);
      p.r0 = _mm512_abs_pd(r0s);
      p.beta = k.partial_volume(p.r0);
      p.alive = _mm512_mask_cmp_pd_mask(p.m, r0s, _mm512_setzero_pd(), _CMP_GT_OQ);
    }
    vectors(q, p.m, p.dx, p.dy, p.dz);
    p.r = _mm512_sqrt_pd(_mm512_fmadd_pd(p.dz, p.dz, _mm512_fmadd_pd(p.dy, p.dy, _mm512_mul_pd(p.dx, p.dx))));
    return p;
  }

  // Stage 2: stretches, forces, i-side sums, flags, stretches into sv.
  __attribute__((always_inline)) Ends8 forces(const Pre8& p, std::size_t q, double* __restrict sv) {
    const __mmask8 m = p.m;
    const __m512d r = p.r, r0 = p.r0, dx = p.dx, dy = p.dy, dz = p.dz;
    __m512d dr = _mm512_sub_pd(r, r0);
    dr = _mm512_maskz_mov_pd(_mm512_cmp_pd_mask(_mm512_abs_pd(dr), k.near0, _CMP_NLT_UQ), dr);  // |dr| < near0: 0
    hits |= _mm512_mask_cmp_pd_mask(m, r, _mm512_min_pd(_mm512_mul_pd(k.c09, r0), k.cdmax), _CMP_LT_OQ);
    const __m512d inv = _mm512_div_pd(k.one, _mm512_mul_pd(r, r0));
    const __m512d s = _mm512_mul_pd(dr, _mm512_mul_pd(r, inv));
    const __m512d f = _mm512_mul_pd(_mm512_mul_pd(k.cc, s), p.beta);
    const __mmask8 alive = p.alive;
    const __m512d g = _mm512_maskz_mov_pd(alive, _mm512_sub_pd(_mm512_setzero_pd(), _mm512_mul_pd(r0, inv)));  // -1/r
    __m512d vj = vvi;
    if constexpr (!Uniform)
      vj = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), m, _mm256_maskz_loadu_epi32(m, partner + q), a.vol, 8);
    const __m512d fg = _mm512_mul_pd(f, g);
    const __m512d ti = _mm512_mul_pd(fg, vj), tj = Uniform ? ti : _mm512_mul_pd(fg, vvi);
    fx = _mm512_mask3_fmadd_pd(dx, ti, fx, m);
    fy = _mm512_mask3_fmadd_pd(dy, ti, fy, m);
    fz = _mm512_mask3_fmadd_pd(dz, ti, fz, m);
    const __m512d sq = _mm512_mask_blend_pd(alive, k.inf, s);
    _mm512_store_pd(sv + q, sq);
    mn = _mm512_mask_min_pd(mn, m, mn, sq);
    over |= _mm512_mask_cmp_pd_mask(alive, sq, vthr, _CMP_GT_OQ) & _mm512_cmp_pd_mask(sq, k.inf, _CMP_LT_OQ);
    Ends8 out{_mm512_mul_pd(dx, tj), _mm512_mul_pd(dy, tj), _mm512_mul_pd(dz, tj), sq, m, _mm512_setzero_pd()};
    if constexpr (Energy) energy(m, alive, s, r0, p.beta, vj, ti, tj, dx, dy, dz, out);
    return out;
  }

  // PMB's micropotential shares (laws/pmb.hpp: 1/2 (1/2 c s^2 r0) beta per end) and the virial
  // 1/2 (V_i t_i + V_j t_j) d (x) d of the bonds in m (pair_row's energy terms, lane by lane).
  __attribute__((always_inline)) void energy(__mmask8 m, __mmask8 alive, __m512d s, __m512d r0, __m512d beta,
                                             __m512d vj, __m512d ti, __m512d tj, __m512d dx, __m512d dy, __m512d dz,
                                             Ends8& out) {
    const __m512d half = _mm512_set1_pd(0.5);
    const __m512d en = _mm512_mul_pd(
        _mm512_mul_pd(half, _mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(half, k.cc), s), s), r0)), beta);
    e = _mm512_mask_add_pd(e, alive, e, _mm512_mul_pd(en, vj));
    out.e = _mm512_maskz_mov_pd(alive, _mm512_mul_pd(en, vvi));
    const __m512d wv = _mm512_mul_pd(half, _mm512_add_pd(_mm512_mul_pd(vvi, ti), _mm512_mul_pd(vj, tj)));
    const __m512d wx = _mm512_mul_pd(wv, dx), wy = _mm512_mul_pd(wv, dy), wz = _mm512_mul_pd(wv, dz);
    w[0] = _mm512_mask3_fmadd_pd(wx, dx, w[0], m);
    w[1] = _mm512_mask3_fmadd_pd(wy, dy, w[1], m);
    w[2] = _mm512_mask3_fmadd_pd(wz, dz, w[2], m);
    w[3] = _mm512_mask3_fmadd_pd(wx, dy, w[3], m);
    w[4] = _mm512_mask3_fmadd_pd(wx, dz, w[4], m);
    w[5] = _mm512_mask3_fmadd_pd(wy, dz, w[5], m);
  }
};

// One row of PMB bonds (see the top of this file); Periodic is kNone or kShift, Energy adds the
// energies and the virial.
// Software-pipelined in three stages: the lengths of vector q+2 (square root), the forces of
// q+1 (division) and the window updates of q are issued together, three independent chains (the
// schedulers hold too few operations to overlap one vector's whole chain with the next).
template <int Periodic, bool Uniform, bool Energy, bool Coded>
__attribute__((always_inline)) inline RowSums pmb_row512(const PmbConst8& kc, const RowArgs& a, std::size_t i,
                                                         std::int64_t k0, std::int64_t k1, const Window& win,
                                                         double* __restrict sv) {
  const auto L = static_cast<std::size_t>(k1 - k0);
  const double thr = a.can_break ? min_of(a.s0[i], a.s0_min) : kInf;
  PmbRow8<Periodic, Uniform, Energy, Coded> row(kc, a, i, k0, L, thr);
  // Three stages in flight: lengths of vector q+2, forces of q+1, window updates of q.
  const Pre8 first = row.lengths(0);
  Pre8 next{};
  if (8 < L) next = row.lengths(8);
  Ends8 cur = row.forces(first, 0, sv);
  for (std::size_t q = 0; q < L; q += 8) {
    Pre8 after{};
    if (q + 16 < L) after = row.lengths(q + 16);
    Ends8 ends{};
    if (q + 8 < L) ends = row.forces(next, q + 8, sv);
    scatter8(win.F, row.partner + q, win.lo, cur.m, cur.gx, cur.gy, cur.gz, cur.s);
    if constexpr (Energy) scatter_energy8(win.E, row.partner + q, win.lo, cur.m, cur.e);
    cur = ends;
    next = after;
  }
  RowSums rs = pmb_row512_tail<Energy>(a, i, k0, L, win, sv, row.fx, row.fy, row.fz, row.mn, row.e, thr, row.hits != 0,
                                       row.over != 0);
  if constexpr (Energy)
    for (int c = 0; c < 6; ++c) rs.w[c] = _mm512_reduce_add_pd(row.w[c]);
  return rs;
}

// row_loop's block form for PMB: rows() runs a thread's rows [lo, mid), the constants set once,
// no call per row. Periodic: the rows holding a shifted bond subtract the bonds' images. It takes
// coded lengths as they are (kTakesCodes).
// noinline: OpenMP outlines row_loop's parallel region without this file's target flags.
template <bool Periodic, bool Uniform, bool Energy>
struct PmbRows512 {
  static constexpr bool kTakesCodes = true;
  double c;
  template <bool Coded>
  RowSums rows_of(const RowArgs& a, std::size_t lo, std::size_t mid, const std::int64_t* off, const Window& win,
                  double* __restrict sv) const;
  __attribute__((noinline)) RowSums rows(const RowArgs& a, std::size_t lo, std::size_t mid, const std::int64_t* off,
                                         const Window& win, double* __restrict sv) const;
};

template <bool Periodic, bool Uniform, bool Energy>
RowSums PmbRows512<Periodic, Uniform, Energy>::rows(const RowArgs& a, std::size_t lo, std::size_t mid,
                                                    const std::int64_t* off, const Window& win,
                                                    double* __restrict sv) const {
  return a.code != nullptr ? rows_of<true>(a, lo, mid, off, win, sv) : rows_of<false>(a, lo, mid, off, win, sv);
}

template <bool Periodic, bool Uniform, bool Energy>
template <bool Coded>
__attribute__((always_inline)) inline RowSums PmbRows512<Periodic, Uniform, Energy>::rows_of(
    const RowArgs& a, std::size_t lo, std::size_t mid, const std::int64_t* off, const Window& win,
    double* __restrict sv) const {
  const PmbConst8 kc(c, a);
  RowSums total;
  for (std::size_t i = lo; i < mid; ++i) {
    if (off[i + 1] == off[i]) continue;
    const RowSums r = Periodic && a.row_shifted[i] != 0
                          ? pmb_row512<kShift, Uniform, Energy, Coded>(kc, a, i, off[i], off[i + 1], win, sv)
                          : pmb_row512<kNone, Uniform, Energy, Coded>(kc, a, i, off[i], off[i + 1], win, sv);
    total.contacts += r.contacts;
    total.broken += r.broken;
    if constexpr (Energy)
      for (int q = 0; q < 6; ++q) total.w[q] += r.w[q];  // in row order, as row_loop sums per-row results
  }
  return total;
}
